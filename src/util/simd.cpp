// SPDX-License-Identifier: Apache-2.0
#include "util/simd.hpp"

#include <hwy/highway.h>
#include <hwy/targets.h>

#include <cstdlib>
#include <mutex>
#include <string_view>

#include "kdskip/error.hpp"
#include "util/text.hpp"

namespace kdskip::simd {

namespace {

// The compiled targets this CPU runs, best first (Highway: lower bit = better).
std::int64_t runnable_targets() { return hwy::SupportedTargets() & (HWY_TARGETS | HWY_STATIC_TARGET); }

void apply_environment() {
    const char* env = std::getenv("KDSKIP_SIMD");
    const std::string want = ascii_lower(env ? env : "");
    if (want.empty() || want == "best") return;
    if (want == "baseline") {
        // Every target but the one this file is compiled for (no -m flags:
        // the portable baseline).
        hwy::DisableTargets(~std::int64_t(HWY_STATIC_TARGET));
        return;
    }
    // A target by name (avx2, sse4, ...; for benchmarks and tests): disable
    // the better ones.
    std::string names;
    for (std::int64_t rest = runnable_targets(); rest; rest &= rest - 1) {
        const std::int64_t target = rest & -rest;
        if (ascii_lower(hwy::TargetName(target)) == want) {
            hwy::DisableTargets(target - 1);
            return;
        }
        names += ", \"" + ascii_lower(hwy::TargetName(target)) + "\"";
    }
    throw Error("KDSKIP_SIMD must be \"best\", \"baseline\" or a target this CPU runs" + names + "; got \"" +
                std::string(env) + "\"");
}

}  // namespace

void init() {
    static std::once_flag once;
    std::call_once(once, apply_environment);
}

std::string target_name() {
    init();
    const std::int64_t targets = runnable_targets();
    // The lowest set bit is the best target (Highway orders them so).
    return hwy::TargetName(targets & -targets);
}

}  // namespace kdskip::simd
