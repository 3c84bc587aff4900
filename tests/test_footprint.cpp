// SPDX-License-Identifier: Apache-2.0
// The hybrid renderer's screen-space ray bounds (src/render/footprint.hpp)
// against brute force: every ray that meets a (padded) box is covered, and
// its interval inside the box lies within the pixel's [t_lo, t_hi], for
// perspective cameras outside, near and inside the boxes, and orthographic
// ones; the footprint boxes of the block distances (empty_space.hpp) hold
// every occupied cell; and the fast builder's bits-only classify() and its
// tree from the bits equal a full build.
#include <gtest/gtest.h>

#include <algorithm>
#include <climits>
#include <cmath>
#include <random>

#include "builders/fast.hpp"
#include "kdskip/procedural.hpp"
#include "render/empty_space.hpp"
#include "render/footprint.hpp"
#include "render/view.hpp"

namespace kdskip {
namespace {

using detail::CellBox;

// The exact (double) interval of a ray inside a box, or false.
bool ray_box(const detail::Ray& r, const double lo[3], const double hi[3], double& te, double& tx) {
    te = 0;
    tx = INFINITY;
    for (int a = 0; a < 3; ++a) {
        if (r.dir[a] == 0) {
            if (r.origin[a] < lo[a] || r.origin[a] > hi[a]) return false;
            continue;
        }
        double t0 = (lo[a] - r.origin[a]) / r.dir[a], t1 = (hi[a] - r.origin[a]) / r.dir[a];
        if (t0 > t1) std::swap(t0, t1);
        te = std::max(te, t0);
        tx = std::min(tx, t1);
    }
    return te <= tx;
}

TEST(RayBounds, CoverEveryRayThroughABox) {
    const Volume v = Volume::zeros(Dims{60, 50, 40}, ScalarType::UInt8, {1.0, 1.25, 0.8});
    const double spacing[3] = {1.0, 1.25, 0.8};
    std::mt19937 rng(7);
    std::vector<CellBox> boxes;
    for (int i = 0; i < 12; ++i) {
        CellBox b;
        for (int a = 0; a < 3; ++a) {
            const int n = int(v.dims()[std::size_t(a)]) - 1;
            b.lo[a] = int(rng() % std::uint32_t(n - 8));
            b.hi[a] = b.lo[a] + 1 + int(rng() % 8);
        }
        boxes.push_back(b);
    }
    std::vector<Camera> cams;
    for (double dist : {0.3, 0.8, 1.0, 2.5}) {  // 0.3: the eye inside the volume, among the boxes
        Camera c;
        c.azimuth = 17 + 40 * dist;
        c.elevation = -25 + 10 * dist;
        c.distance = dist;
        c.fov = dist < 1 ? 100 : 30;
        cams.push_back(c);
    }
    Camera ortho;
    ortho.ortho = true;
    ortho.azimuth = 90;  // axis-aligned rays
    ortho.elevation = 0;
    cams.push_back(ortho);
    Camera ortho2 = ortho;
    ortho2.azimuth = -33;
    ortho2.elevation = 61;
    ortho2.distance = 0.2;  // the image plane inside the volume
    cams.push_back(ortho2);
    const double pad = 0.5;
    const int w = 61, h = 47;
    int hits = 0, covered_misses = 0;
    for (const Camera& cam : cams) {
        const detail::View view(cam, v, w, h);
        detail::RayBounds bounds;
        detail::compute_ray_bounds(view, spacing, pad, boxes, w, h, 2, bounds);
        ASSERT_EQ(bounds.t_lo.size(), std::size_t(w * h));
        std::int64_t covered = 0;
        for (int py = 0; py < h; ++py)
            for (int px = 0; px < w; ++px) {
                const detail::Ray r = view.ray(px, py);
                const std::size_t i = std::size_t(py * w + px);
                const bool cov = bounds.t_lo[i] <= bounds.t_hi[i];
                covered += cov;
                bool any = false;
                for (const CellBox& b : boxes) {
                    double lo[3], hi[3], te, tx;
                    for (int a = 0; a < 3; ++a) {
                        lo[a] = (b.lo[a] - pad) * spacing[a];
                        hi[a] = (b.hi[a] + pad) * spacing[a];
                    }
                    if (!ray_box(r, lo, hi, te, tx)) continue;
                    any = true;
                    ++hits;
                    ASSERT_TRUE(cov) << "pixel " << px << "," << py << " az " << cam.azimuth;
                    EXPECT_LE(double(bounds.t_lo[i]), te) << "pixel " << px << "," << py << " az " << cam.azimuth;
                    EXPECT_GE(double(bounds.t_hi[i]), tx) << "pixel " << px << "," << py << " az " << cam.azimuth;
                }
                covered_misses += cov && !any;
            }
        EXPECT_EQ(covered, bounds.covered);
    }
    EXPECT_GT(hits, 1000);
    // Conservative, but not everything: some rays meet no box and are not covered.
    int uncovered = 0;
    {
        const detail::View view(cams[3], v, w, h);
        detail::RayBounds bounds;
        detail::compute_ray_bounds(view, spacing, pad, boxes, w, h, 1, bounds);
        uncovered = int(w * h - bounds.covered);
    }
    EXPECT_GT(uncovered, w * h / 4);
}

TEST(RayBounds, NoBoxesCoverNothing) {
    const Volume v = Volume::zeros(Dims{10, 10, 10}, ScalarType::UInt8);
    const double spacing[3] = {1, 1, 1};
    const detail::View view(Camera{}, v, 8, 8);
    detail::RayBounds bounds;
    detail::compute_ray_bounds(view, spacing, 1, {}, 8, 8, 2, bounds);
    EXPECT_EQ(bounds.covered, 0);
}

TEST(BlockDistance, FootprintBoxesHoldEveryOccupiedCell) {
    using detail::BlockDistance;
    constexpr int F = BlockDistance::kFootprintCells;
    for (const Dims dims : {Dims{70, 37, 45}, Dims{161, 43, 97}}) {
        const Volume v = procedural::sparse_blobs(dims, 4, std::uint32_t(dims[0]));
        detail::FastBuilder builder(2);
        builder.prepare(v, Mode::Cell);
        BlockDistance blocks;
        for (const double lo : {60.0, 200.0, 255.2}) {
            builder.classify(TransferFunction::alpha_range(lo, 255.5));
            const detail::CellBitsView bits = builder.cell_bits();
            blocks.build(bits, 2);
            // Brute force: per F^3 block holding an occupied cell (x-fastest
            // order), the box of its 4^3 blocks that hold one, in cells.
            std::vector<CellBox> want;
            for (std::int64_t z = 0; z < bits.grid[2]; z += F)
                for (std::int64_t y = 0; y < bits.grid[1]; y += F)
                    for (std::int64_t x = 0; x < bits.grid[0]; x += F) {
                        CellBox b{{INT32_MAX, INT32_MAX, INT32_MAX}, {-1, -1, -1}};
                        for (std::int64_t cz = z; cz < std::min(z + F, bits.grid[2]); ++cz)
                            for (std::int64_t cy = y; cy < std::min(y + F, bits.grid[1]); ++cy)
                                for (std::int64_t cx = x; cx < std::min(x + F, bits.grid[0]); ++cx) {
                                    if (!bits.occupied(cx, cy, cz)) continue;
                                    const std::int64_t c[3] = {cx, cy, cz};
                                    for (int a = 0; a < 3; ++a) {
                                        b.lo[a] = std::min(b.lo[a], std::int32_t(c[a] / 4 * 4));
                                        b.hi[a] = std::max(b.hi[a], std::int32_t(std::min<std::int64_t>(c[a] / 4 * 4 + 4, bits.grid[std::size_t(a)])));
                                    }
                                }
                        if (b.hi[0] >= 0) want.push_back(b);
                    }
            const auto& got = blocks.footprint_boxes();
            ASSERT_EQ(got.size(), want.size()) << "lo " << lo;
            for (std::size_t i = 0; i < want.size(); ++i)
                for (int a = 0; a < 3; ++a) {
                    EXPECT_EQ(got[i].lo[a], want[i].lo[a]) << "box " << i << " axis " << a << ", lo " << lo;
                    EXPECT_EQ(got[i].hi[a], want[i].hi[a]) << "box " << i << " axis " << a << ", lo " << lo;
                }
        }
    }
}

TEST(FastBuilder, ClassifyAndTreeFromBitsEqualABuild) {
    const Volume v = procedural::sparse_blobs({77, 64, 50}, 6, 3);
    detail::FastBuilder full(2), lazy(2);
    full.prepare(v, Mode::Cell);
    lazy.prepare(v, Mode::Cell);
    for (const double lo : {50.0, 180.0, 255.2}) {
        const auto tf = TransferFunction::alpha_range(lo, 255.5);
        const TreeParams params{4, 1000, 20};
        const Tree want = full.build(tf, params);
        const std::int64_t occupied = lazy.classify(tf);
        EXPECT_EQ(occupied, want.occupied);
        const detail::CellBitsView a = full.cell_bits(), b = lazy.cell_bits();
        for (std::int64_t z = 0; z < a.grid[2]; ++z)
            for (std::int64_t y = 0; y < a.grid[1]; ++y)
                for (std::int64_t x = 0; x < a.grid[0]; ++x)
                    ASSERT_EQ(a.occupied(x, y, z), b.occupied(x, y, z)) << x << "," << y << "," << z;
        EXPECT_EQ(lazy.tree_from_bits(tf, params), want) << "lo " << lo;
    }
}

}  // namespace
}  // namespace kdskip
