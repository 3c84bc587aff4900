#include "util/simd.hpp"

#include <hwy/highway.h>
#include <hwy/targets.h>

#include <cstdlib>
#include <mutex>
#include <string_view>

#include "kdskip/error.hpp"

namespace kdskip::simd {

namespace {

void apply_environment() {
    const char* env = std::getenv("KDSKIP_SIMD");
    const std::string_view want = env ? env : "";
    if (want.empty() || want == "best") return;
    if (want == "baseline") {
        // Every target but the one this file is compiled for (no -m flags:
        // the portable baseline).
        hwy::DisableTargets(~std::int64_t(HWY_STATIC_TARGET));
        return;
    }
    throw Error("KDSKIP_SIMD must be \"best\" or \"baseline\", got \"" + std::string(want) + "\"");
}

}  // namespace

void init() {
    static std::once_flag once;
    std::call_once(once, apply_environment);
}

std::string target_name() {
    init();
    const std::int64_t targets = hwy::SupportedTargets() & HWY_TARGETS;
    // The lowest set bit is the best target (Highway orders them so).
    return hwy::TargetName(targets & -targets);
}

}  // namespace kdskip::simd
