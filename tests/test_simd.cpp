// SPDX-License-Identifier: Apache-2.0
// Runtime SIMD dispatch (src/util/simd.hpp) through the CLI: KDSKIP_SIMD
// picks the target (baseline = the portable scalar path), the build's JSON
// names it, every target gives the same tree, and a bad value is one clear
// error.
#include <nlohmann/json.hpp>

#include <cstdlib>

#include "kdskip/io.hpp"
#include "test_util.hpp"

namespace kdskip {
namespace {

// Runs `kdskip build` on `path` with KDSKIP_SIMD=simd (unset if empty).
testing::CliRun build_with(const std::string& simd, const std::filesystem::path& path, const std::string& mode) {
    if (simd.empty())
        ::unsetenv("KDSKIP_SIMD");
    else
        ::setenv("KDSKIP_SIMD", simd.c_str(), 1);
    auto r = testing::run_cli("build " + path.string() + " --dims 150,41,37 --type uint8 --alpha-range 40:255 --mode " +
                              mode + " --json");
    ::unsetenv("KDSKIP_SIMD");
    return r;
}

// A small procedural volume in a temporary raw file.
std::filesystem::path blobs_file() {
    const auto path = std::filesystem::temp_directory_path() / ("kdskip_simd_" + std::to_string(::getpid()) + ".raw");
    save_raw(procedural::sparse_blobs({150, 41, 37}), path, true);
    return path;
}

TEST(Simd, EveryTargetGivesTheSameTreeAndBaselineIsScalar) {
    const auto path = blobs_file();
    for (const std::string mode : {"voxel", "cell"}) {
        const auto best = build_with("", path, mode);
        ASSERT_EQ(best.status, 0) << best.err;
        const auto want = nlohmann::json::parse(best.out);
        ASSERT_GT(want["nodes"].size(), 1u);
        const auto base = build_with("baseline", path, mode);
        ASSERT_EQ(base.status, 0) << base.err;
        const auto got = nlohmann::json::parse(base.out);
        EXPECT_EQ(got["simd_target"], "SCALAR");
        EXPECT_EQ(got["nodes"], want["nodes"]);
        EXPECT_EQ(got["leaves"], want["leaves"]);
        // Each target this CPU runs, by name, as the error message lists them.
        for (const std::string target : {"avx3", "avx2", "sse4"}) {
            const auto r = build_with(target, path, mode);
            if (r.status != 0) {
                EXPECT_NE(r.err.find("a target this CPU runs"), std::string::npos) << r.err;
                continue;  // not on this CPU
            }
            const auto j = nlohmann::json::parse(r.out);
            EXPECT_EQ(j["nodes"], want["nodes"]) << target;
        }
    }
    std::filesystem::remove(path);
}

TEST(Simd, UnknownTargetIsAnError) {
    const auto path = blobs_file();
    const auto r = build_with("avx9000", path, "voxel");
    std::filesystem::remove(path);
    EXPECT_EQ(r.status, 2);
    EXPECT_NE(r.err.find("kdskip: error: KDSKIP_SIMD must be"), std::string::npos) << r.err;
}

// The renderer reads KDSKIP_SIMD before any parallel region: a bad value is
// the usual one-line error in every skip mode, not an abort in a worker.
TEST(Simd, UnknownTargetIsAnErrorWhenRendering) {
    const auto path = blobs_file();
    const auto png = std::filesystem::path(path).replace_extension(".png");
    ::setenv("KDSKIP_SIMD", "avx9000", 1);
    for (const char* skip : {"none", "grid", "kdtree", "hybrid"}) {
        const auto r = testing::run_cli("render " + path.string() + " --dims 150,41,37 --type uint8 --alpha-range 40:255"
                                        " --threads 2 --size 32x32 --force --skip " + std::string(skip) + " --out " +
                                        png.string());
        EXPECT_EQ(r.status, 2) << skip << ": " << r.err;
        EXPECT_NE(r.err.find("kdskip: error: KDSKIP_SIMD must be"), std::string::npos) << skip << ": " << r.err;
    }
    ::unsetenv("KDSKIP_SIMD");
    std::filesystem::remove(path);
    std::filesystem::remove(png);
}

}  // namespace
}  // namespace kdskip
