// SPDX-License-Identifier: Apache-2.0
#pragma once
// A 1-bit-per-cell occupancy grid stored block by block, as the fast builder
// classifies into it and its split sweeps it: blocks of 32x4x4 cells, each
// one 64-byte cache line of 16 32-bit rows (row (yy, zz) is word 4 * zz + yy,
// bit xx is cell x = 32 * bx + xx), and per block column (by, bz) -- the
// blocks of 4x4 rows along x -- a mask of its non-zero blocks. A block
// outside its column's mask has a zero line: the builder clears the line of
// a block that turns empty (the renderer reads bits without the masks).
// CellBitsView (cell_bits.hpp) is the read-only view of it.
#include <array>
#include <bit>
#include <cstdint>
#include <vector>

#include "kdskip/tree.hpp"
#include "occupancy/cell_bits.hpp"

namespace kdskip::detail {

class CellBitGrid {
public:
    // The block shape is the view's: one definition of the layout.
    static constexpr std::int32_t kBlockX = CellBitsView::kBlockX, kBlockY = CellBitsView::kBlockY,
                                  kBlockZ = CellBitsView::kBlockZ;
    static constexpr int kRows = kBlockY * kBlockZ;  // rows (words) per block

    // One block's bits: row (yy, zz) of its 32x4x4 cells is the word
    // rows[4 * zz + yy]; rows beyond the grid stay zero.
    struct alignas(64) Block {
        std::uint32_t rows[kRows];
    };

    CellBitGrid() = default;
    // A grid of `cells` cells per axis, every block zero.
    explicit CellBitGrid(const std::array<std::int64_t, 3>& cells) { reset(cells); }
    void reset(const std::array<std::int64_t, 3>& cells);

    const std::array<std::int64_t, 3>& cells() const { return cells_; }
    const std::array<std::int64_t, 3>& blocks() const { return blocks_; }
    // Block columns (by, bz), index bz * blocks()[1] + by.
    std::int64_t columns() const { return blocks_[1] * blocks_[2]; }
    std::int64_t block_count() const { return blocks_[0] * columns(); }

    // Block (bx, by, bz) is block(column, bx) with column = bz * blocks()[1] + by.
    Block& block(std::int64_t column, std::int64_t bx) { return blocks_data_[std::size_t(column * blocks_[0] + bx)]; }
    const Block& block(std::int64_t column, std::int64_t bx) const {
        return blocks_data_[std::size_t(column * blocks_[0] + bx)];
    }
    const Block* column_blocks(std::int64_t column) const { return blocks_data_.data() + column * blocks_[0]; }
    Block* column_blocks(std::int64_t column) { return blocks_data_.data() + column * blocks_[0]; }

    // The non-zero mask of a block column: bit bx of word bx / 64.
    const std::uint64_t* column_mask(std::int64_t column) const { return nonzero_.data() + column * column_words_; }
    void set_nonzero(std::int64_t column, std::int64_t bx, bool on) {
        std::uint64_t& m = nonzero_[std::size_t(column * column_words_ + (bx >> 6))];
        const std::uint64_t bit = std::uint64_t{1} << (bx & 63);
        m = on ? (m | bit) : (m & ~bit);
    }
    // Has the block column a non-zero block at all?
    bool is_live(std::int64_t column) const { return any_nonzero(column_mask(column), 0, blocks_[0] - 1); }

    // Word m of a column mask, only its bits bx in [w0, w1].
    static std::uint64_t mask_word(const std::uint64_t* mask, std::int64_t m, std::int64_t w0, std::int64_t w1) {
        std::uint64_t bits = mask[m];
        if (m == (w0 >> 6)) bits &= ~std::uint64_t{0} << (w0 & 63);
        if (m == (w1 >> 6)) bits &= ~std::uint64_t{0} >> (63 - (w1 & 63));
        return bits;
    }
    // Has the column with mask `mask` a non-zero block bx in [w0, w1]?
    static bool any_nonzero(const std::uint64_t* mask, std::int64_t w0, std::int64_t w1) {
        for (std::int64_t m = w0 >> 6; m <= (w1 >> 6); ++m)
            if (mask_word(mask, m, w0, w1)) return true;
        return false;
    }
    // fn(bx) for the non-zero blocks bx in [w0, w1] of a column, in order.
    // Always inlined: so that in a kernel compiled for a SIMD target (where
    // fn is) fn is inlined too, not called per block from a baseline copy.
    template <class Fn>
    [[gnu::always_inline]] static void for_each_nonzero(const std::uint64_t* mask, std::int64_t w0, std::int64_t w1, Fn&& fn) {
        for (std::int64_t m = w0 >> 6; m <= (w1 >> 6); ++m)
            for (std::uint64_t bits = mask_word(mask, m, w0, w1); bits; bits &= bits - 1)
                fn(m * 64 + std::countr_zero(bits));
    }

    // Tight box (grid coordinates) of the occupied cells of block (column,
    // bx), kEmptyBox if none, and their count added to `count`. Not for
    // inner loops (one dispatch per call): the builder calls the kernel
    // (cell_bit_grid-inl.h) directly.
    Box block_box(std::int64_t column, std::int64_t bx, std::int64_t& count) const;

    CellBitsView view() const;
    std::size_t bytes() const { return blocks_data_.capacity() * sizeof(Block) + nonzero_.capacity() * sizeof(std::uint64_t); }

private:
    std::array<std::int64_t, 3> cells_{0, 0, 0};
    std::array<std::int64_t, 3> blocks_{0, 0, 0};
    std::vector<Block> blocks_data_;       // index column * blocks_[0] + bx
    std::int64_t column_words_ = 0;        // 64-bit words per column mask
    std::vector<std::uint64_t> nonzero_;   // per column: bit bx = block not zero
};

}  // namespace kdskip::detail
