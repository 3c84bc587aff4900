// SPDX-License-Identifier: Apache-2.0
// CellBitGrid: allocation, its view, and block_box through dynamic dispatch
// (this file is compiled once per SIMD target by hwy/foreach_target.h).
#undef HWY_TARGET_INCLUDE
#define HWY_TARGET_INCLUDE "occupancy/cell_bit_grid.cpp"
#include <hwy/foreach_target.h>  // IWYU pragma: keep

#include <hwy/highway.h>

#include "occupancy/cell_bit_grid-inl.h"
#include "occupancy/cell_bit_grid.hpp"

HWY_BEFORE_NAMESPACE();
namespace kdskip::HWY_NAMESPACE {

Box GridBlockBox(const detail::CellBitGrid::Block& block, std::int64_t bx, std::int64_t by, std::int64_t bz,
                 std::int64_t& count) {
    return block_box(block, bx, by, bz, count);
}

}  // namespace kdskip::HWY_NAMESPACE
HWY_AFTER_NAMESPACE();

#if HWY_ONCE
#include "util/simd.hpp"

namespace kdskip {
HWY_EXPORT(GridBlockBox);

namespace detail {

void CellBitGrid::reset(const std::array<std::int64_t, 3>& cells) {
    cells_ = cells;
    blocks_ = {(cells[0] + kBlockX - 1) / kBlockX, (cells[1] + kBlockY - 1) / kBlockY,
               (cells[2] + kBlockZ - 1) / kBlockZ};
    blocks_data_.assign(std::size_t(block_count()), Block{});
    column_words_ = (blocks_[0] + 63) / 64;
    nonzero_.assign(std::size_t(columns() * column_words_), 0);
}

Box CellBitGrid::block_box(std::int64_t column, std::int64_t bx, std::int64_t& count) const {
    if (!CellBitsView::mask_bit(column_mask(column), bx)) return kEmptyBox;
    simd::init();
    return HWY_DYNAMIC_DISPATCH(GridBlockBox)(block(column, bx), bx, column % blocks_[1], column / blocks_[1], count);
}

CellBitsView CellBitGrid::view() const {
    static_assert(sizeof(Block) == 16 * sizeof(std::uint32_t));  // the view's 16 words per block
    CellBitsView v;
    v.grid = cells_;
    v.blocks = blocks_;
    v.rows = blocks_data_.empty() ? nullptr : blocks_data_.data()->rows;
    v.nonzero = nonzero_.data();
    v.column_words = column_words_;
    return v;
}

}  // namespace detail
}  // namespace kdskip
#endif  // HWY_ONCE
