// SPDX-License-Identifier: Apache-2.0
// The public ray traversal (include/kdskip/traversal.hpp) against brute
// force: on trees from the builders over random volumes and on a hand-made
// tree far deeper than the iterator's stack, random rays, axis-aligned rays
// and rays lying exactly in split planes get exactly the leaves they meet,
// front to back, each with its interval, and every point of the ray lies in
// the interval of the leaf holding it.
#include <gtest/gtest.h>

#include <algorithm>
#include <random>
#include <set>

#include "kdskip/builder.hpp"
#include "kdskip/procedural.hpp"
#include "kdskip/traversal.hpp"
#include "test_util.hpp"

namespace kdskip {
namespace {

std::vector<LeafInterval> walk(const Tree& tree, const TraversalRay& ray) {
    LeafIterator it(tree.nodes.data(), std::int32_t(tree.nodes.size()), tree.grid_dims, ray);
    std::vector<LeafInterval> out;
    LeafInterval leaf;
    while (it.next(leaf)) out.push_back(leaf);
    return out;
}

// Checks one ray: the leaves equal the brute-force set (every leaf tested on
// its own), in front-to-back order, with the brute-force intervals, and each
// sampled point's grid element lies in a yielded leaf whose interval holds
// its t.
void check_ray(const Tree& tree, const TraversalRay& ray, const std::string& what) {
    const auto got = walk(tree, ray);
    std::set<std::int32_t> expected;
    for (std::int32_t n = 0; n < std::int32_t(tree.nodes.size()); ++n) {
        double te, tx;
        if (tree.nodes[std::size_t(n)].is_leaf() && ray_meets_box(ray, tree.grid_dims.data(), tree.nodes[std::size_t(n)].box, te, tx))
            expected.insert(n);
    }
    std::set<std::int32_t> seen;
    for (std::size_t i = 0; i < got.size(); ++i) {
        const auto& l = got[i];
        ASSERT_TRUE(tree.nodes[std::size_t(l.node)].is_leaf()) << what;
        EXPECT_TRUE(seen.insert(l.node).second) << what << ": leaf " << l.node << " twice";
        double te, tx;
        ASSERT_TRUE(ray_meets_box(ray, tree.grid_dims.data(), tree.nodes[std::size_t(l.node)].box, te, tx)) << what;
        EXPECT_EQ(l.t_enter, te) << what;
        EXPECT_EQ(l.t_exit, tx) << what;
        EXPECT_LE(l.t_enter, l.t_exit) << what;
        if (i > 0) {
            EXPECT_LE(got[i - 1].t_exit, l.t_enter) << what << ": leaf " << i << " out of order";
        }
    }
    EXPECT_EQ(seen, expected) << what;
    // Points along the ray: the leaf holding a point's element was yielded,
    // with the point's t inside its interval.
    if (!(ray.t_max < 1e300)) return;
    for (int s = 0; s <= 64; ++s) {
        const double t = ray.t_min + (ray.t_max - ray.t_min) * s / 64.0;
        std::array<std::int32_t, 3> e{};
        bool inside = true;
        for (int a = 0; a < 3; ++a) {
            const double p = ray.o[a] + t * ray.d[a];
            if (p < 0 || p > double(tree.grid_dims[std::size_t(a)])) inside = false;
            e[std::size_t(a)] = std::int32_t(std::clamp<double>(std::floor(p), 0, double(tree.grid_dims[std::size_t(a)] - 1)));
        }
        if (!inside) continue;
        for (const auto& l : got) {
            const Box& b = tree.nodes[std::size_t(l.node)].box;
            if (!b.contains(e[0], e[1], e[2])) continue;
            // Points on a face may be in the neighbour's element: allow rounding.
            EXPECT_GE(t, l.t_enter - 1e-9 * (1 + std::abs(t))) << what;
            EXPECT_LE(t, l.t_exit + 1e-9 * (1 + std::abs(t))) << what;
        }
        bool held = false;
        for (const auto& leaf : tree.leaves) held = held || leaf.contains(e[0], e[1], e[2]);
        if (!held) continue;
        bool yielded = false;
        for (const auto& l : got) yielded = yielded || tree.nodes[std::size_t(l.node)].box.contains(e[0], e[1], e[2]);
        EXPECT_TRUE(yielded) << what << ": point at t " << t << " in a leaf not yielded";
    }
}

// Rays of every kind through a tree's grid.
void check_random_rays(const Tree& tree, std::uint32_t seed, int count, const std::string& what) {
    std::mt19937 rng(seed);
    std::uniform_real_distribution<double> u(-0.3, 1.3), dir(-1, 1);
    const auto& g = tree.grid_dims;
    std::vector<std::int32_t> internal;
    for (std::int32_t n = 0; n < std::int32_t(tree.nodes.size()); ++n)
        if (!tree.nodes[std::size_t(n)].is_leaf()) internal.push_back(n);
    for (int i = 0; i < count; ++i) {
        std::array<double, 3> o, d;
        for (int a = 0; a < 3; ++a) {
            o[std::size_t(a)] = u(rng) * double(g[std::size_t(a)]);
            d[std::size_t(a)] = dir(rng);
        }
        const int kind = i % 5;
        if (kind == 1) d[std::size_t(rng() % 3)] = 0;  // parallel to a face
        if (kind == 2) {                               // axis-aligned, integer origin
            const int keep = int(rng() % 3);
            for (int a = 0; a < 3; ++a) {
                if (a != keep) d[std::size_t(a)] = 0;
                o[std::size_t(a)] = std::floor(o[std::size_t(a)]);
            }
        }
        if (kind == 3 && !internal.empty()) {  // exactly inside a split plane
            const Node& n = tree.nodes[std::size_t(internal[rng() % internal.size()])];
            o[std::size_t(n.axis)] = double(n.split);
            d[std::size_t(n.axis)] = 0;
        }
        if (d[0] == 0 && d[1] == 0 && d[2] == 0) d[0] = 1;
        const double t_min = kind == 4 ? 0.0 : -1e3, t_max = kind == 4 ? 1e300 : 1e3;
        check_ray(tree, make_traversal_ray(o, d, t_min, t_max), what + ", ray " + std::to_string(i));
        if (::testing::Test::HasFailure()) return;
    }
}

TEST(Traversal, MatchesBruteForceOnBuiltTrees) {
    const int rays = testing::quick() ? 150 : 600;
    int trees = 0;
    for (std::uint32_t seed = 1; seed <= 4; ++seed) {
        const Volume blobs = procedural::sparse_blobs({33 + int(seed), 29, 26 + 2 * int(seed)}, 8, seed);
        const Volume noise = procedural::random({21, 18 + int(seed), 17}, ScalarType::UInt8, 0.05, 100, 255, 0, seed);
        for (const Volume* v : {&blobs, &noise})
            for (const TreeParams params : {TreeParams{}, TreeParams{4, 1000, 20}, TreeParams{1, 1000000, 1000000}}) {
                auto builder = make_builder("fast", 1);
                builder->prepare(*v, Mode::Cell);
                const Tree tree = builder->build(TransferFunction::alpha_range(60, 255), params);
                if (tree.empty()) continue;
                ++trees;
                check_random_rays(tree, seed * 7 + std::uint32_t(params.dl), rays,
                                  "seed " + std::to_string(seed) + ", dl " + std::to_string(params.dl));
                if (HasFailure()) return;
            }
    }
    EXPECT_GE(trees, 16);
}

TEST(Traversal, DeepTreesRestartFromTheRoot) {
    // A chain: split after every cell along x, leaves [i, i+1) x [0,4) x [0,4)
    // down to depth 40, far beyond the stack of 16. Rays running towards -x
    // defer a leaf at every level, so the stack overflows and restarts.
    Tree tree;
    const std::int32_t n = 41;
    tree.grid_dims = {n, 4, 4};
    std::function<std::int32_t(std::int32_t)> chain = [&](std::int32_t lo) {
        const std::int32_t index = std::int32_t(tree.nodes.size());
        tree.nodes.push_back(Node{});
        tree.nodes.back().box = Box{{lo, 0, 0}, {n, 4, 4}};
        if (lo + 1 < n) {
            tree.nodes[std::size_t(index)].axis = 0;
            tree.nodes[std::size_t(index)].split = lo + 1;
            const std::int32_t leaf = std::int32_t(tree.nodes.size());
            tree.nodes.push_back(Node{});
            tree.nodes.back().box = Box{{lo, 0, 0}, {lo + 1, 4, 4}};
            tree.leaves.push_back(tree.nodes.back().box);
            tree.nodes[std::size_t(index)].child[0] = leaf;
            const std::int32_t rest = chain(lo + 1);
            tree.nodes[std::size_t(index)].child[1] = rest;
        } else {
            tree.leaves.push_back(tree.nodes.back().box);
        }
        return index;
    };
    chain(0);
    for (double dx : {-1.0, 1.0, -0.3}) {
        const auto ray = make_traversal_ray({dx < 0 ? n + 2.0 : -2.0, 1.5, 2.5}, {dx, 0.01, 0}, 0, 1e3);
        const auto got = walk(tree, ray);
        ASSERT_EQ(got.size(), std::size_t(n)) << dx;
        check_ray(tree, ray, "chain, dx " + std::to_string(dx));
    }
    check_random_rays(tree, 5, 300, "chain");
}

TEST(Traversal, EmptyTreeAndMissingRays) {
    Tree empty;
    empty.grid_dims = {4, 4, 4};
    EXPECT_TRUE(walk(empty, make_traversal_ray({0, 0, 0}, {1, 1, 1}, 0, 10)).empty());
    const Volume v = procedural::sparse_blobs({20, 20, 20}, 3, 1);
    auto builder = make_builder("fast", 1);
    builder->prepare(v, Mode::Cell);
    const Tree tree = builder->build(TransferFunction::alpha_range(40, 255));
    ASSERT_FALSE(tree.empty());
    // Pointing away from the grid, and stopping before it.
    EXPECT_TRUE(walk(tree, make_traversal_ray({-5, 5, 5}, {-1, 0, 0}, 0, 100)).empty());
    EXPECT_TRUE(walk(tree, make_traversal_ray({-5, 5, 5}, {1, 0, 0}, 0, 1)).empty());
}

}  // namespace
}  // namespace kdskip
