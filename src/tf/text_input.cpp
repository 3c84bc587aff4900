// SPDX-License-Identifier: Apache-2.0
#include "tf/text_input.hpp"

#include <algorithm>
#include <fstream>
#include <iterator>

#include "kdskip/error.hpp"

namespace kdskip::tf_detail {

std::string read_text_file(const std::filesystem::path& path, std::uintmax_t max_bytes, std::string_view what) {
    const std::string where = path.string();
    std::error_code ec;
    if (!std::filesystem::exists(path, ec)) throw Error(ErrorCode::NotFound, where + ": no such file");
    if (std::filesystem::is_directory(path, ec))
        throw Error(ErrorCode::Io, where + ": is a directory, not " + std::string(what));
    const auto size = std::filesystem::file_size(path, ec);
    if (ec) throw Error(ErrorCode::Io, where + ": cannot read (" + ec.message() + ")");
    if (size > max_bytes) throw Error(ErrorCode::Format, where + ": too large for " + std::string(what));
    std::ifstream in(path, std::ios::binary);
    if (!in) throw Error(ErrorCode::Io, where + ": cannot open");
    std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    if (text.find_first_not_of(" \t\r\n") == std::string::npos) throw Error(ErrorCode::Format, where + ": empty file");
    return text;
}

nlohmann::json parse_json(std::string_view text, const std::string& source, std::string_view needs) {
    if (const std::size_t nul = text.find('\0'); nul != std::string_view::npos)
        throw Error(ErrorCode::Format, source + ": malformed JSON (a NUL byte at offset " + std::to_string(nul) + ")");
    const auto depth_limit = [&](int depth, nlohmann::json::parse_event_t event, nlohmann::json&) {
        if ((event == nlohmann::json::parse_event_t::array_start ||
             event == nlohmann::json::parse_event_t::object_start) && depth >= kMaxJsonDepth)
            throw Error(ErrorCode::Format, source + ": malformed JSON (nested deeper than " +
                                               std::to_string(kMaxJsonDepth) + " levels; " + std::string(needs) + ")");
        return true;
    };
    try {
        return nlohmann::json::parse(text, depth_limit);
    } catch (const nlohmann::json::exception& e) {
        std::string what = e.what();
        std::replace(what.begin(), what.end(), '\n', ' ');
        throw Error(ErrorCode::Format, source + ": malformed JSON (" + what + ")");
    }
}

}  // namespace kdskip::tf_detail
