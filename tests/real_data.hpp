// SPDX-License-Identifier: Apache-2.0
#pragma once
// The real volumes some tests need, and how such a test says they are
// missing: never a silent pass. Without the data a test is skipped with
// kNoDataMarker in its message (make test counts them: cmake/missing_data.sh);
// with KDSKIP_REQUIRE_DATA=1 (CI, .ci/run) it fails instead.
#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <string_view>

namespace kdskip::testing {

// The folder of the real volumes: $KDSKIP_DATA_DIR, else CMake's
// KDSKIP_DATA_DIR (default ../shared/data next to the repository).
inline std::filesystem::path shared_data() {
    const char* env = std::getenv("KDSKIP_DATA_DIR");
    return env && *env ? std::filesystem::path(env) : std::filesystem::path(KDSKIP_DATA_DIR_DEFAULT);
}

inline bool data_required() {
    const char* env = std::getenv("KDSKIP_REQUIRE_DATA");
    return env && *env && std::string_view(env) != "0";
}

inline constexpr std::string_view kNoDataMarker = "kdskip: real-volume test without its data:";

}  // namespace kdskip::testing

// Ends the test for want of real data: skipped, or failed where the data is
// required. `what` is streamed (KDSKIP_SKIP_NO_DATA("no .raw files in " << dir)).
#define KDSKIP_SKIP_NO_DATA(what)                                                                       \
    do {                                                                                                \
        if (::kdskip::testing::data_required())                                                         \
            FAIL() << what << " (KDSKIP_REQUIRE_DATA is set)";                                          \
        GTEST_SKIP() << ::kdskip::testing::kNoDataMarker << " " << what << " (set KDSKIP_DATA_DIR)"; \
    } while (0)

// Ends the test unless `path` (a file or folder of the real data) exists.
#define KDSKIP_NEED_DATA(path) \
    do {                       \
        if (!std::filesystem::exists(path)) KDSKIP_SKIP_NO_DATA(path << " is absent"); \
    } while (0)
