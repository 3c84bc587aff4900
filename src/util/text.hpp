// SPDX-License-Identifier: Apache-2.0
#pragma once
// ASCII case folding for names the user types: file suffixes (".RAW",
// ".Nrrd"), preset and SIMD target names. Locale-free on purpose: a Turkish
// locale must not turn "I" into a dotless i and miss ".TIF".
#include <string>
#include <string_view>

namespace kdskip {

inline std::string ascii_lower(std::string_view s) {
    std::string out(s);
    for (char& c : out)
        if (c >= 'A' && c <= 'Z') c = static_cast<char>(c - 'A' + 'a');
    return out;
}

// `suffix` in lower case: ends_with_nocase("a.NRRD", ".nrrd") is true.
inline bool ends_with_nocase(std::string_view s, std::string_view suffix) {
    return s.size() >= suffix.size() && ascii_lower(s.substr(s.size() - suffix.size())) == suffix;
}

}  // namespace kdskip
