// SPDX-License-Identifier: Apache-2.0
#pragma once
// Private helpers of the readers of text headers (NRRD, MetaImage): trimmed
// values, whitespace-separated words, and numbers that are the whole word.
#include <cctype>
#include <charconv>
#include <cstdint>
#include <istream>
#include <map>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "io/detail.hpp"

namespace kdskip::io_detail {

inline std::string_view trim(std::string_view s) {
    while (!s.empty() && std::isspace(static_cast<unsigned char>(s.front()))) s.remove_prefix(1);
    while (!s.empty() && std::isspace(static_cast<unsigned char>(s.back()))) s.remove_suffix(1);
    return s;
}

// Whitespace-separated words; runs of spaces count as one ("short  int").
inline std::vector<std::string_view> words(std::string_view s) {
    std::vector<std::string_view> out;
    for (s = trim(s); !s.empty(); s = trim(s)) {
        std::size_t n = 0;
        while (n < s.size() && !std::isspace(static_cast<unsigned char>(s[n]))) ++n;
        out.push_back(s.substr(0, n));
        s.remove_prefix(n);
    }
    return out;
}

// `s` (trimmed, an optional '+') as a T, or nullopt unless all of it is one.
template <class T>
std::optional<T> number(std::string_view s) {
    s = trim(s);
    if (!s.empty() && s.front() == '+') s.remove_prefix(1);  // from_chars refuses a '+'
    T v{};
    const auto [end, ec] = std::from_chars(s.data(), s.data() + s.size(), v);
    if (s.empty() || ec != std::errc() || end != s.data() + s.size()) return std::nullopt;
    return v;
}

// A header's "key: value" (NRRD) or "Key = Value" (MetaImage) fields.
using HeaderFields = std::map<std::string, std::string, std::less<>>;

// The value of `key`, or null when the header has no such field.
inline const std::string* find_field(const HeaderFields& fields, std::string_view key) {
    const auto it = fields.find(key);
    return it == fields.end() ? nullptr : &it->second;
}

// Reads the next line of a text header into `line` (without its "\n" or
// "\r\n"), counting every byte in `consumed`; false at the end of the file.
// Bounded: past `limit` bytes it fails with `too_long`, so that a binary file
// without newlines is never slurped as a "line".
inline bool read_header_line(std::istream& in, std::string& line, std::uint64_t& consumed, std::uint64_t limit,
                             const std::string& where, const char* too_long) {
    line.clear();
    for (int c; (c = in.get()) != std::char_traits<char>::eof();) {
        if (++consumed > limit) fail(where, too_long);
        if (c == '\n') {
            if (!line.empty() && line.back() == '\r') line.pop_back();
            return true;
        }
        line.push_back(static_cast<char>(c));
    }
    return !line.empty();
}

}  // namespace kdskip::io_detail
