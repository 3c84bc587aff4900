// SPDX-License-Identifier: Apache-2.0
// The hybrid renderer's block distances (src/render/empty_space.hpp) against
// brute force: per 4^3-cell block the Chebyshev distance, in blocks and
// capped, to the nearest block holding an occupied cell of the fast
// builder's bits, across volumes of odd sizes and TF changes.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>

#include "builders/fast.hpp"
#include "kdskip/procedural.hpp"
#include "render/empty_space.hpp"

namespace kdskip {
namespace {

// Chebyshev distance from (bx, by, bz) to the nearest set entry of
// `occupied` (n[0] x n[1] x n[2], x fastest), capped at `cap`.
int brute_distance(const std::vector<std::uint8_t>& occupied, const std::array<std::int32_t, 3>& n, std::int32_t bx,
                   std::int32_t by, std::int32_t bz, int cap) {
    int best = cap;
    for (std::int32_t z = 0; z < n[2]; ++z)
        for (std::int32_t y = 0; y < n[1]; ++y)
            for (std::int32_t x = 0; x < n[0]; ++x)
                if (occupied[std::size_t((z * n[1] + y) * n[0] + x)])
                    best = std::min(best, std::max({std::abs(x - bx), std::abs(y - by), std::abs(z - bz)}));
    return best;
}

TEST(BlockDistance, MatchesBruteForce) {
    for (const Dims dims : {Dims{70, 37, 45}, Dims{130, 9, 17}, Dims{5, 66, 33}}) {
        const Volume v = procedural::random(dims, ScalarType::UInt8, 0.002, 100, 255, 0, std::uint32_t(dims[0]));
        detail::FastBuilder builder(2);
        builder.prepare(v, Mode::Cell);
        detail::BlockDistance blocks;
        for (const double lo : {90.0, 200.0, 255.5}) {
            builder.build(TransferFunction::alpha_range(lo, 255.5));
            const detail::CellBitsView bits = builder.cell_bits();
            blocks.build(bits, 2);
            const auto& n = blocks.dims();
            std::vector<std::uint8_t> occupied(std::size_t(n[0] * n[1] * n[2]), 0);
            for (std::int64_t z = 0; z < bits.grid[2]; ++z)
                for (std::int64_t y = 0; y < bits.grid[1]; ++y)
                    for (std::int64_t x = 0; x < bits.grid[0]; ++x)
                        if (bits.occupied(x, y, z)) occupied[std::size_t(((z / 4) * n[1] + y / 4) * n[0] + x / 4)] = 1;
            int checked = 0;
            for (std::int32_t bz = 0; bz < n[2]; ++bz)
                for (std::int32_t by = 0; by < n[1]; ++by)
                    for (std::int32_t bx = 0; bx < n[0]; ++bx) {
                        const int best = brute_distance(occupied, n, bx, by, bz, detail::BlockDistance::kMaxDistance);
                        ASSERT_EQ(int(blocks.distance(bx, by, bz)), best)
                            << "block " << bx << "," << by << "," << bz << " of " << dims[0] << "x" << dims[1] << "x" << dims[2];
                        ++checked;
                    }
            EXPECT_GT(checked, 0);
        }
    }
}

// The coarse level (16^3-cell blocks, a coarse block occupied when one of
// its 4^3 blocks is at distance 0) and the box of the occupied blocks,
// against brute force over the fine distances, on volumes big enough for
// coarse distances beyond 1, and on one with nothing visible.
TEST(BlockDistance, CoarseLevelAndOccupiedBoxMatchBruteForce) {
    using detail::BlockDistance;
    for (const Dims dims : {Dims{200, 71, 90}, Dims{66, 129, 35}}) {
        const Volume v = procedural::sparse_blobs(dims, 3, std::uint32_t(dims[1]));
        detail::FastBuilder builder(2);
        builder.prepare(v, Mode::Cell);
        detail::BlockDistance blocks;
        for (const double lo : {60.0, 200.0, 255.2}) {  // the last: no voxel visible
            builder.build(TransferFunction::alpha_range(lo, 255.5));
            const detail::CellBitsView bits = builder.cell_bits();
            blocks.build(bits, 2);
            const auto& n = blocks.dims();
            const auto& nc = blocks.coarse_dims();
            std::vector<std::uint8_t> coarse_occupied(std::size_t(nc[0] * nc[1] * nc[2]), 0);
            std::array<std::int32_t, 3> lo_box{n[0], n[1], n[2]}, hi_box{-1, -1, -1};
            for (std::int32_t bz = 0; bz < n[2]; ++bz)
                for (std::int32_t by = 0; by < n[1]; ++by)
                    for (std::int32_t bx = 0; bx < n[0]; ++bx)
                        if (blocks.distance(bx, by, bz) == 0) {
                            const std::array<std::int32_t, 3> b{bx, by, bz};
                            coarse_occupied[std::size_t(((bz / 4) * nc[1] + by / 4) * nc[0] + bx / 4)] = 1;
                            for (int a = 0; a < 3; ++a) {
                                lo_box[std::size_t(a)] = std::min(lo_box[std::size_t(a)], b[std::size_t(a)]);
                                hi_box[std::size_t(a)] = std::max(hi_box[std::size_t(a)], b[std::size_t(a)]);
                            }
                        }
            const bool none = hi_box[0] < 0;
            for (int a = 0; a < 3; ++a) {
                const std::size_t i = std::size_t(a);
                EXPECT_EQ(blocks.occupied_lo()[i], none ? 0 : lo_box[i] * 4) << "axis " << a << ", lo " << lo;
                EXPECT_EQ(blocks.occupied_hi()[i],
                          none ? 0 : std::min<std::int32_t>((hi_box[i] + 1) * 4, std::int32_t(bits.grid[i])))
                    << "axis " << a << ", lo " << lo;
            }
            int beyond_one = 0;
            for (std::int32_t cz = 0; cz < nc[2]; ++cz)
                for (std::int32_t cy = 0; cy < nc[1]; ++cy)
                    for (std::int32_t cx = 0; cx < nc[0]; ++cx) {
                        const int best = brute_distance(coarse_occupied, nc, cx, cy, cz, BlockDistance::kMaxCoarseDistance);
                        ASSERT_EQ(int(blocks.coarse_distance(cx, cy, cz)), best)
                            << "coarse block " << cx << "," << cy << "," << cz << ", lo " << lo;
                        beyond_one += best > 1;
                    }
            EXPECT_GT(beyond_one, 0) << "lo " << lo;
        }
    }
}

}  // namespace
}  // namespace kdskip
