// SPDX-License-Identifier: Apache-2.0
#pragma once
// Numbers in messages: the shortest text that reads back as the same double
// ("1e-09", "0.25", "64"), where std::to_string's fixed six decimals would
// say "0.000000" for 1e-9.
#include <charconv>
#include <string>

namespace kdskip {

inline std::string format_number(double v) {
    char buf[32];
    const auto result = std::to_chars(buf, buf + sizeof buf, v);
    return std::string(buf, result.ptr);
}

}  // namespace kdskip
