// SPDX-License-Identifier: Apache-2.0
#pragma once
#include <chrono>

namespace kdskip {

// Wall-clock stopwatch in milliseconds.
class Stopwatch {
public:
    Stopwatch() : start_(std::chrono::steady_clock::now()) {}
    double ms() const {
        return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start_).count();
    }
    // Milliseconds since the last lap (or construction), and restart.
    double lap() {
        auto now = std::chrono::steady_clock::now();
        double d = std::chrono::duration<double, std::milli>(now - start_).count();
        start_ = now;
        return d;
    }

private:
    std::chrono::steady_clock::time_point start_;
};

}  // namespace kdskip
