// SPDX-License-Identifier: Apache-2.0
#pragma once
// The input side shared by the tf layer's text files (ParaView presets,
// label tables): a small text file read whole with its size bounded, and
// JSON parsed with its nesting bounded, each problem a one-line
// kdskip::Error naming the file.
#include <cstdint>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>
#include <string_view>

namespace kdskip::tf_detail {

// The whole of `path`, a regular file of at most `max_bytes` holding more
// than white space. `what` names the kind of file in the messages ("a
// transfer function file", "a label table"): "PATH: too large for WHAT".
std::string read_text_file(const std::filesystem::path& path, std::uintmax_t max_bytes, std::string_view what);

// Arrays and objects nested deeper than this are refused.
inline constexpr int kMaxJsonDepth = 64;

// `text` as JSON, or Error(Format) "SOURCE: malformed JSON (...)". A NUL
// byte is refused (nlohmann's lexer would take it for the end), and so is
// nesting deeper than kMaxJsonDepth, as it is met (a megabyte of "[[[[..."
// would otherwise build millions of arrays); `needs` says how deep a valid
// document goes, for that message ("a preset needs 3").
nlohmann::json parse_json(std::string_view text, const std::string& source, std::string_view needs);

}  // namespace kdskip::tf_detail
