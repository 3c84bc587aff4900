// SPDX-License-Identifier: Apache-2.0
// The fast builder's bit grid (src/occupancy/cell_bit_grid.hpp) on its own:
// random bit patterns written block by block, then read back through the
// view, the per-block tight boxes (a SIMD kernel: run the suite with
// KDSKIP_SIMD=baseline / avx2 / ... for each target) and the non-zero masks,
// all against brute force over the cells.
#include <gtest/gtest.h>

#include <random>
#include <vector>

#include "occupancy/cell_bit_grid.hpp"

namespace kdskip {
namespace {

using detail::CellBitGrid;

// A grid with a random pattern: blocks zero, full of random bits, sparse, or
// zero but marked non-zero (as the builder leaves a mixed block none of whose
// cells is occupied; a block marked zero always has a zero line). Returns the
// cells it holds.
std::vector<std::uint8_t> fill(CellBitGrid& g, std::mt19937& rng) {
    const auto& c = g.cells();
    const auto& nb = g.blocks();
    std::vector<std::uint8_t> cells(std::size_t(c[0] * c[1] * c[2]), 0);
    std::uniform_int_distribution<int> kind(0, 3);
    std::uniform_int_distribution<std::uint32_t> word;
    for (std::int64_t column = 0; column < g.columns(); ++column)
        for (std::int64_t bx = 0; bx < nb[0]; ++bx) {
            const int k = kind(rng);
            CellBitGrid::Block& b = g.block(column, bx);
            for (int r = 0; r < CellBitGrid::kRows; ++r)
                b.rows[r] = k == 0 || k == 3 ? 0u : k == 2 ? word(rng) & word(rng) & word(rng) : word(rng);
            const bool nonzero = k != 0;  // 3: a zero line marked non-zero
            g.set_nonzero(column, bx, nonzero);
            const std::int64_t by = column % nb[1], bz = column / nb[1];
            for (int r = 0; r < CellBitGrid::kRows; ++r) {
                const std::int64_t y = by * 4 + r % 4, z = bz * 4 + r / 4;
                if (y >= c[1] || z >= c[2]) {
                    b.rows[r] = 0;  // rows beyond the grid stay zero
                    continue;
                }
                for (int xx = 0; xx < 32; ++xx) {
                    const std::int64_t x = bx * 32 + xx;
                    if (x >= c[0]) {
                        b.rows[r] &= ~(~0u << xx);  // and so do bits beyond it
                        break;
                    }
                    if (nonzero && (b.rows[r] >> xx & 1u)) cells[std::size_t((z * c[1] + y) * c[0] + x)] = 1;
                }
            }
        }
    return cells;
}

TEST(CellBitGrid, ViewBoxesAndMasksMatchBruteForce) {
    std::mt19937 rng(11);
    for (const std::array<std::int64_t, 3> dims :
         {std::array<std::int64_t, 3>{70, 9, 13}, {200, 5, 3}, {4100, 4, 4}, {31, 33, 2}, {1, 1, 1}}) {
        CellBitGrid g(dims);
        ASSERT_EQ(g.blocks(), (std::array<std::int64_t, 3>{(dims[0] + 31) / 32, (dims[1] + 3) / 4, (dims[2] + 3) / 4}));
        for (int round = 0; round < 3; ++round) {
            const auto cells = fill(g, rng);
            const detail::CellBitsView v = g.view();
            std::int64_t mismatches = 0;
            for (std::int64_t z = 0; z < dims[2]; ++z)
                for (std::int64_t y = 0; y < dims[1]; ++y)
                    for (std::int64_t x = 0; x < dims[0]; ++x)
                        mismatches += v.occupied(x, y, z) != (cells[std::size_t((z * dims[1] + y) * dims[0] + x)] != 0);
            ASSERT_EQ(mismatches, 0);
            const auto& nb = g.blocks();
            for (std::int64_t column = 0; column < g.columns(); ++column) {
                const std::int64_t by = column % nb[1], bz = column / nb[1];
                std::vector<std::int64_t> live;
                for (std::int64_t bx = 0; bx < nb[0]; ++bx) {
                    // Brute-force box and count of the block's cells.
                    Box want = kEmptyBox;
                    std::int64_t want_count = 0;
                    for (std::int64_t z = bz * 4; z < std::min(dims[2], bz * 4 + 4); ++z)
                        for (std::int64_t y = by * 4; y < std::min(dims[1], by * 4 + 4); ++y)
                            for (std::int64_t x = bx * 32; x < std::min(dims[0], bx * 32 + 32); ++x)
                                if (cells[std::size_t((z * dims[1] + y) * dims[0] + x)]) {
                                    ++want_count;
                                    want = box_union(want, Box{{std::int32_t(x), std::int32_t(y), std::int32_t(z)},
                                                               {std::int32_t(x + 1), std::int32_t(y + 1), std::int32_t(z + 1)}});
                                }
                    std::int64_t count = 0;
                    const Box got = g.block_box(column, bx, count);
                    EXPECT_EQ(count, want_count);
                    EXPECT_EQ(got.empty(), want.empty());
                    if (!want.empty()) {
                        EXPECT_EQ(got, want);
                    }
                    if (v.block_nonzero(bx, by, bz)) live.push_back(bx);
                }
                EXPECT_EQ(g.is_live(column), !live.empty());
                // Every sub-range of the column's blocks (crossing 64-bit words in the long grid).
                std::uniform_int_distribution<std::int64_t> pick(0, nb[0] - 1);
                for (int t = 0; t < 8; ++t) {
                    std::int64_t w0 = pick(rng), w1 = pick(rng);
                    if (w0 > w1) std::swap(w0, w1);
                    std::vector<std::int64_t> seen, want_seen;
                    CellBitGrid::for_each_nonzero(g.column_mask(column), w0, w1, [&](std::int64_t bx) { seen.push_back(bx); });
                    for (const std::int64_t bx : live)
                        if (bx >= w0 && bx <= w1) want_seen.push_back(bx);
                    EXPECT_EQ(seen, want_seen);
                    EXPECT_EQ(CellBitGrid::any_nonzero(g.column_mask(column), w0, w1), !want_seen.empty());
                }
            }
        }
    }
}

TEST(CellBitGrid, ResetClearsEverything) {
    CellBitGrid g({64, 8, 8});
    g.block(3, 1).rows[5] = 0xffu;
    g.set_nonzero(3, 1, true);
    ASSERT_TRUE(g.is_live(3));
    g.reset({64, 8, 8});
    for (std::int64_t column = 0; column < g.columns(); ++column) EXPECT_FALSE(g.is_live(column));
    EXPECT_EQ(g.block(3, 1).rows[5], 0u);
    g.reset({0, 8, 8});
    EXPECT_EQ(g.block_count(), 0);
    EXPECT_GT(CellBitGrid({64, 8, 8}).bytes(), std::size_t(8 * 16 * 4 - 1));
}

}  // namespace
}  // namespace kdskip
