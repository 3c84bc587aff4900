// SPDX-License-Identifier: Apache-2.0
#pragma once
// Numbers in messages: the shortest text that reads back as the same double
// ("1e-09", "0.25", "64"), where std::to_string's fixed six decimals would
// say "0.000000" for 1e-9.
#include <charconv>
#include <cmath>
#include <optional>
#include <string>
#include <string_view>

namespace kdskip {

inline std::string format_number(double v) {
    char buf[32];
    const auto result = std::to_chars(buf, buf + sizeof buf, v);
    return std::string(buf, result.ptr);
}

// The finite decimal number that is all of `text` ("0.5", "-3", "1e-320"),
// or nullopt: no hex, no "inf" or "nan", no spaces, nothing after it. The
// one parser of numbers in options, so that every option reads them alike.
inline std::optional<double> parse_finite(std::string_view text) {
    double v = 0;
    const char* end = text.data() + text.size();
    const auto [ptr, ec] = std::from_chars(text.data(), end, v);
    if (text.empty() || ec != std::errc() || ptr != end || !std::isfinite(v)) return std::nullopt;
    return v;
}

}  // namespace kdskip
