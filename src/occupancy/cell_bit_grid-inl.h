// SPDX-License-Identifier: Apache-2.0
// Kernels on the blocks of a CellBitGrid (cell_bit_grid.hpp), one 64-byte
// line of 16 rows each: its tight box and count (classification) and its
// rows masked to a node and OR-ed per y and per z (the split's sweep). One
// Highway kernel for every SIMD target, in kdskip::HWY_NAMESPACE; include it
// from translation units that hwy/foreach_target.h compiles per target.

// Per-target include guard (Highway's toggle idiom).
#if defined(KDSKIP_OCCUPANCY_CELL_BIT_GRID_INL_H_) == defined(HWY_TARGET_TOGGLE)
#ifdef KDSKIP_OCCUPANCY_CELL_BIT_GRID_INL_H_
#undef KDSKIP_OCCUPANCY_CELL_BIT_GRID_INL_H_
#else
#define KDSKIP_OCCUPANCY_CELL_BIT_GRID_INL_H_
#endif

#include <hwy/highway.h>

#include <bit>
#include <cstdint>
#include <cstring>

#include "occupancy/cell_bit_grid.hpp"
#include "util/simd_ops-inl.h"

HWY_BEFORE_NAMESPACE();
namespace kdskip::HWY_NAMESPACE {

// A block's line in vectors of up to 16 lanes (one on AVX-512, two on AVX2,
// four on SSE4, sixteen single lanes on the scalar target) ...
using LineTag = hn::CappedTag<std::uint32_t, detail::CellBitGrid::kRows>;
// ... and in quads, the 4 rows of one z (or the 4 y of a sweep's run).
using QuadTag = hn::CappedTag<std::uint32_t, 4>;

// Tight box (grid coordinates) of the occupied cells of block (bx, by, bz),
// kEmptyBox if none; adds their count to `count`.
HWY_INLINE Box block_box(const detail::CellBitGrid::Block& block, std::int64_t bx, std::int64_t by, std::int64_t bz,
                         std::int64_t& count) {
    using Grid = detail::CellBitGrid;
    const LineTag d;
    std::uint64_t empty = 0;  // bit 4 * zz + yy: row (yy, zz) empty (Eq: one instruction less than Ne)
    for (std::size_t j = 0; j < Grid::kRows; j += hn::MaxLanes(d))
        empty |= mask_bits(d, hn::Eq(hn::Load(d, block.rows + j), hn::Zero(d))) << j;
    const std::uint64_t rows = ~empty & 0xffffu;  // the non-empty rows
    if (!rows) return kEmptyBox;
    // The OR and the count of the rows, two at a time.
    std::uint64_t pairs[Grid::kRows / 2], all = 0;
    std::memcpy(pairs, block.rows, sizeof pairs);
    for (const std::uint64_t p : pairs) {
        count += std::popcount(p);
        all |= p;
    }
    const auto x = std::uint32_t(all | all >> 32);
    // y: the union of the four nibbles; z: which nibbles are non-zero.
    const auto r = std::uint32_t(rows);
    const std::uint32_t y = (r | r >> 4 | r >> 8 | r >> 12) & 0xfu;
    std::uint32_t z = r | r >> 1;
    z = (z | z >> 2) & 0x1111u;
    z = (z | z >> 3) & 0x0303u;
    z = (z | z >> 6) & 0xfu;
    auto lo = [](std::uint32_t m) { return std::countr_zero(m); };
    auto hi = [](std::uint32_t m) { return 32 - std::countl_zero(m); };
    return Box{{std::int32_t(bx * Grid::kBlockX + lo(x)), std::int32_t(by * Grid::kBlockY + lo(y)),
                std::int32_t(bz * Grid::kBlockZ + lo(z))},
               {std::int32_t(bx * Grid::kBlockX + hi(x)), std::int32_t(by * Grid::kBlockY + hi(y)),
                std::int32_t(bz * Grid::kBlockZ + hi(z))}};
}

// The rows of a block that lie inside a node, as a mask of the line's lanes
// (all-ones for row r if bit r of `rows` is set): made once per block column
// of the node, held in registers across its blocks.
class RowsInside {
public:
    explicit RowsInside(std::uint32_t rows) {
        HWY_ALIGN static constexpr std::uint32_t kRowBit[detail::CellBitGrid::kRows] = {
            1u << 0, 1u << 1, 1u << 2,  1u << 3,  1u << 4,  1u << 5,  1u << 6,  1u << 7,
            1u << 8, 1u << 9, 1u << 10, 1u << 11, 1u << 12, 1u << 13, 1u << 14, 1u << 15};
        const LineTag d;
        const auto bits = hn::Set(d, rows);
        for (std::size_t i = 0; i < kVectors; ++i)
            lanes[i] = hn::VecFromMask(d, hn::TestBit(bits, hn::Load(d, kRowBit + i * hn::MaxLanes(d))));
    }
    static constexpr std::size_t kVectors = detail::CellBitGrid::kRows / hn::MaxLanes(LineTag());
    hn::Vec<LineTag> lanes[kVectors];
};

// The split's sweep of one block: its rows masked to a node (the rows
// `inside`, the bits of xmask) and OR-ed per y into y_run[0..3] (if need_y)
// and, as a whole line, into z_rows[0..15] (if need_z: per z its four rows
// apart, word 4 * zz + yy, reduced per z later). Returns (if need_rows,
// else 0) the masked rows that are non-empty, bit 4 * zz + yy.
HWY_INLINE std::uint32_t sweep_block(const detail::CellBitGrid::Block& block, const RowsInside& inside,
                                     std::uint32_t xmask, bool need_y, bool need_z, bool need_rows,
                                     std::uint32_t* y_run, std::uint32_t* z_rows) {
    using Grid = detail::CellBitGrid;
    const LineTag d;
    HWY_ALIGN std::uint32_t masked[Grid::kRows];
    const auto xm = hn::Set(d, xmask);
    std::uint64_t empty = 0;
    for (std::size_t i = 0; i < RowsInside::kVectors; ++i) {
        const std::size_t j = i * hn::MaxLanes(d);
        const auto r = hn::And(hn::Load(d, block.rows + j), hn::And(inside.lanes[i], xm));
        hn::Store(r, d, masked + j);
        if (need_z) hn::StoreU(hn::Or(hn::LoadU(d, z_rows + j), r), d, z_rows + j);
        if (need_rows) empty |= mask_bits(d, hn::Eq(r, hn::Zero(d))) << j;
    }
    const QuadTag q;
    if (need_y)
        for (std::size_t j = 0; j < 4; j += hn::MaxLanes(q)) {  // rows (j.., zz) of the four z
            const auto v = hn::Or(hn::Or(hn::Load(q, masked + j), hn::Load(q, masked + 4 + j)),
                                  hn::Or(hn::Load(q, masked + 8 + j), hn::Load(q, masked + 12 + j)));
            hn::StoreU(hn::Or(hn::LoadU(q, y_run + j), v), q, y_run + j);
        }
    return need_rows ? ~std::uint32_t(empty) & 0xffffu : 0u;
}

}  // namespace kdskip::HWY_NAMESPACE
HWY_AFTER_NAMESPACE();

#endif  // per-target include guard
