// SPDX-License-Identifier: Apache-2.0
// The hybrid renderer's block distances (src/render/empty_space.hpp) against
// brute force: per 4^3-cell block the Chebyshev distance, in blocks and
// capped, to the nearest block holding an occupied cell of the fast
// builder's bits, across volumes of odd sizes and TF changes.
#include <gtest/gtest.h>

#include <algorithm>

#include "builders/fast.hpp"
#include "kdskip/procedural.hpp"
#include "render/empty_space.hpp"

namespace kdskip {
namespace {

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
                        int best = detail::BlockDistance::kMaxDistance;
                        for (std::int32_t z = 0; z < n[2]; ++z)
                            for (std::int32_t y = 0; y < n[1]; ++y)
                                for (std::int32_t x = 0; x < n[0]; ++x)
                                    if (occupied[std::size_t((z * n[1] + y) * n[0] + x)])
                                        best = std::min(best, std::max({std::abs(x - bx), std::abs(y - by), std::abs(z - bz)}));
                        ASSERT_EQ(int(blocks.distance(bx, by, bz)), best)
                            << "block " << bx << "," << by << "," << bz << " of " << dims[0] << "x" << dims[1] << "x" << dims[2];
                        ++checked;
                    }
            EXPECT_GT(checked, 0);
        }
    }
}

}  // namespace
}  // namespace kdskip
