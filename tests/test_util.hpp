// SPDX-License-Identifier: Apache-2.0
#pragma once
// Shared helpers of the tests: random TFs and parameters, the spec's tree
// invariants, the real data folder, gzip streams.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>
#include <zlib.h>

#include <algorithm>
#include <array>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include "kdskip/builder.hpp"
#include "kdskip/error.hpp"
#include "kdskip/io.hpp"
#include "kdskip/procedural.hpp"
#include "kdskip/reference.hpp"
#include "real_data.hpp"

namespace kdskip::testing {

// `in` as one gzip stream (level 6), the way .raw.gz / .nii.gz files hold it.
inline std::string gzip(const std::string& in) {
    z_stream zs{};
    EXPECT_EQ(deflateInit2(&zs, 6, Z_DEFLATED, 16 + MAX_WBITS, 8, Z_DEFAULT_STRATEGY), Z_OK);
    std::string out(deflateBound(&zs, in.size()) + 64, '\0');
    zs.next_in = reinterpret_cast<Bytef*>(const_cast<char*>(in.data()));
    zs.avail_in = static_cast<uInt>(in.size());
    zs.next_out = reinterpret_cast<Bytef*>(out.data());
    zs.avail_out = static_cast<uInt>(out.size());
    EXPECT_EQ(deflate(&zs, Z_FINISH), Z_STREAM_END);
    out.resize(zs.total_out);
    deflateEnd(&zs);
    return out;
}

// `in` in base64 with '=' padding (the .vti writer's binary arrays).
inline std::string base64(const std::string& in) {
    static const char* k = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    std::string out;
    for (std::size_t i = 0; i < in.size(); i += 3) {
        const std::size_t n = std::min<std::size_t>(3, in.size() - i);
        std::uint32_t b = 0;
        for (std::size_t j = 0; j < 3; ++j) b = b << 8 | (j < n ? static_cast<unsigned char>(in[i + j]) : 0u);
        for (std::size_t j = 0; j < 4; ++j) out += j <= n ? k[(b >> (18 - 6 * j)) & 63] : '=';
    }
    return out;
}

// The message of the kdskip::Error f() throws, "(no error)" if none.
inline std::string error_of(const std::function<void()>& f) {
    try {
        f();
    } catch (const Error& e) {
        return e.what();
    }
    return "(no error)";
}

// KDSKIP_TEST_QUICK=1 (the sanitizer run) asks tests to trim their largest cases.
inline bool quick() { return std::getenv("KDSKIP_TEST_QUICK") != nullptr; }

// The CLI's exit status, stdout and stderr.
struct CliRun {
    int status;
    std::string out, err;
};

// Runs the CLI with arguments (shell-quoted by the caller where needed).
inline CliRun run_cli(const std::string& args) {
    static int counter = 0;
    const auto err_path = std::filesystem::temp_directory_path() /
                          ("kdskip_cli_err_" + std::to_string(::getpid()) + "_" + std::to_string(counter++));
    const std::string cmd = std::string(KDSKIP_CLI_PATH) + " " + args + " 2>" + err_path.string() + " </dev/null";
    CliRun r;
    FILE* pipe = ::popen(cmd.c_str(), "r");
    std::array<char, 4096> buf;
    std::size_t n;
    while ((n = std::fread(buf.data(), 1, buf.size(), pipe)) > 0) r.out.append(buf.data(), n);
    int raw = ::pclose(pipe);
    r.status = WIFEXITED(raw) ? WEXITSTATUS(raw) : 128 + WTERMSIG(raw);
    std::ifstream e(err_path);
    r.err.assign(std::istreambuf_iterator<char>(e), std::istreambuf_iterator<char>());
    std::filesystem::remove(err_path);
    return r;
}

// The real volumes the tests were built for, in shared_data() (sorted; some
// may be absent at run time), or empty if there were none.
inline std::vector<std::filesystem::path> real_volumes() {
    std::vector<std::filesystem::path> out;
    for (const auto& name : real_volumes_at_build()) out.push_back(shared_data() / name);
    return out;
}

// A random piecewise-linear TF over [lo, hi]: a few points, some with zero
// opacity, sometimes repeated positions (steps) and points outside the range.
inline TransferFunction random_tf(std::mt19937& rng, double lo, double hi) {
    std::uniform_real_distribution<double> u(0, 1);
    if (u(rng) < 0.25) {
        double a = lo + (hi - lo) * u(rng), b = lo + (hi - lo) * u(rng);
        return TransferFunction::alpha_range(std::min(a, b), std::max(a, b));
    }
    std::vector<OpacityPoint> pts;
    const int n = 1 + int(u(rng) * 6);
    for (int i = 0; i < n; ++i) {
        double x = lo - 0.1 * (hi - lo) + 1.2 * (hi - lo) * u(rng);
        if (u(rng) < 0.3) x = std::round(x);
        double alpha = u(rng) < 0.45 ? 0.0 : u(rng);
        pts.push_back({x, alpha});
        if (u(rng) < 0.15) pts.push_back({x, u(rng) < 0.5 ? 0.0 : u(rng)});  // a step
    }
    return TransferFunction::from_points(pts);
}

inline TreeParams random_params(std::mt19937& rng) {
    std::uniform_int_distribution<int> dl(1, 6), leaf(1, 40), gain(1, 50);
    return TreeParams{dl(rng), leaf(rng), gain(rng)};
}

// The properties of spec section 3: every occupied cell in exactly one
// leaf, leaves disjoint, every node box tight, children inside parents and
// on the right side of the split, pre-order listing.
inline void expect_invariants(const Tree& tree, const std::vector<std::uint8_t>& occ, const TreeParams& params) {
    const auto& g = tree.grid_dims;
    std::int64_t occupied = 0;
    for (auto o : occ) occupied += o;
    EXPECT_EQ(tree.occupied, occupied);
    if (occupied == 0) {
        EXPECT_TRUE(tree.nodes.empty());
        EXPECT_TRUE(tree.leaves.empty());
        return;
    }
    ASSERT_FALSE(tree.nodes.empty());
    // Coverage: each occupied cell lies in exactly one leaf; each cell in at
    // most one leaf (disjoint).
    std::vector<std::uint8_t> hits(occ.size(), 0);
    for (const Box& b : tree.leaves)
        for (std::int32_t z = b.lo[2]; z < b.hi[2]; ++z)
            for (std::int32_t y = b.lo[1]; y < b.hi[1]; ++y)
                for (std::int32_t x = b.lo[0]; x < b.hi[0]; ++x) {
                    auto& h = hits[static_cast<std::size_t>((z * g[1] + y) * g[0] + x)];
                    ASSERT_EQ(h, 0) << "leaves overlap at " << x << "," << y << "," << z;
                    h = 1;
                }
    for (std::size_t i = 0; i < occ.size(); ++i)
        if (occ[i]) {
            ASSERT_EQ(hits[i], 1) << "occupied cell " << i << " outside every leaf";
        }
    // Tight boxes and structure.
    auto tight = [&](const Box& r) {
        Box t = kEmptyBox;
        for (std::int32_t z = r.lo[2]; z < r.hi[2]; ++z)
            for (std::int32_t y = r.lo[1]; y < r.hi[1]; ++y)
                for (std::int32_t x = r.lo[0]; x < r.hi[0]; ++x)
                    if (occ[static_cast<std::size_t>((z * g[1] + y) * g[0] + x)])
                        t = box_union(t, Box{{x, y, z}, {x + 1, y + 1, z + 1}});
        return t;
    };
    std::size_t leaf = 0;
    for (std::size_t i = 0; i < tree.nodes.size(); ++i) {
        const Node& n = tree.nodes[i];
        EXPECT_EQ(tight(n.box), n.box) << "node " << i << " box not tight";
        if (n.is_leaf()) {
            EXPECT_EQ(n.axis, -1);
            ASSERT_LT(leaf, tree.leaves.size());
            EXPECT_EQ(tree.leaves[leaf++], n.box);
            continue;
        }
        ASSERT_GE(n.axis, 0);
        EXPECT_EQ((n.split - n.box.lo[n.axis]) % params.dl, 0);
        if (n.child[0] >= 0) {
            EXPECT_EQ(n.child[0], int(i) + 1) << "lower child must follow its parent (pre-order)";
            const Box& c = tree.nodes[std::size_t(n.child[0])].box;
            EXPECT_LE(c.hi[n.axis], n.split);
            EXPECT_EQ(box_union(c, n.box), n.box);
        }
        if (n.child[1] >= 0) {
            const Box& c = tree.nodes[std::size_t(n.child[1])].box;
            EXPECT_GE(c.lo[n.axis], n.split);
            EXPECT_EQ(box_union(c, n.box), n.box);
        }
    }
    EXPECT_EQ(leaf, tree.leaves.size());
}

// A volume of the given type whose values cover the type's range, its
// extremes included, so that byte order, sign and width mistakes of a reader
// or writer show.
inline Volume full_range_volume(ScalarType type, Dims dims) {
    Volume v = Volume::zeros(dims, type);
    dispatch_scalar(type, [&](auto t) {
        using T = decltype(t);
        T* p = v.mutable_as<T>();
        const std::int64_t n = v.voxel_count();
        for (std::int64_t i = 0; i < n; ++i) {
            if constexpr (std::is_floating_point_v<T>)
                p[i] = static_cast<T>(static_cast<double>(i - n / 2) * 0.375);
            else
                p[i] = static_cast<T>(i * 977 - 30000);  // wraps for narrow types (defined in C++20)
        }
        p[0] = std::numeric_limits<T>::lowest();
        p[n - 1] = std::numeric_limits<T>::max();
    });
    return v;
}

// A test with a folder of its own (per process and test, removed after it)
// and helpers to put inputs there.
class TempDirTest : public ::testing::Test {
protected:
    void SetUp() override {
        dir_ = std::filesystem::temp_directory_path() /
               ("kdskip_test_" + std::to_string(::getpid()) + "_" +
                ::testing::UnitTest::GetInstance()->current_test_info()->name());
        std::filesystem::create_directories(dir_);
    }
    void TearDown() override { std::filesystem::remove_all(dir_); }
    // Writes `text` to dir_/name; returns its path.
    std::string write(const std::string& name, const std::string& text) const {
        const auto p = dir_ / name;
        std::ofstream(p, std::ios::binary) << text;
        return p.string();
    }
    // Writes procedural::sparse_blobs as dir_/blobs_XxYxZ_uint8.raw; returns its path.
    std::string blobs(const Dims& dims, int count, std::uint32_t seed) const {
        const auto p = dir_ / ("blobs_" + std::to_string(dims[0]) + "x" + std::to_string(dims[1]) + "x" +
                               std::to_string(dims[2]) + "_uint8.raw");
        save_raw(procedural::sparse_blobs(dims, count, seed), p);
        return p.string();
    }
    std::filesystem::path dir_;
};

}  // namespace kdskip::testing
