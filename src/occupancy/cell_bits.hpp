// SPDX-License-Identifier: Apache-2.0
#pragma once
// A read-only view of a 1-bit-per-cell occupancy grid as the fast builder
// keeps it: blocks of 32x4x4 cells, each one 64-byte line of 16 32-bit rows
// (row (yy, zz) is word 4 * zz + yy, bit xx is cell x = 32 * bx + xx), and
// per block column (by, bz) a mask of its non-zero blocks. Every line holds
// its block's bits, an empty block's too (all zero: the builder clears the
// line of a block that turns empty), so a reader may test any cell's bit
// without the masks; they let a sweep skip empty blocks. The renderer reads
// the bits to skip empty cells.
#include <array>
#include <cstdint>

namespace kdskip::detail {

struct CellBitsView {
    static constexpr std::int64_t kBlockX = 32, kBlockY = 4, kBlockZ = 4;

    std::array<std::int64_t, 3> grid{0, 0, 0};    // cells per axis
    std::array<std::int64_t, 3> blocks{0, 0, 0};  // blocks per axis
    const std::uint32_t* rows = nullptr;          // 16 words per block, block (bx, by, bz) at index ((bz * blocks[1] + by) * blocks[0] + bx)
    const std::uint64_t* nonzero = nullptr;       // column_words words per block column (by, bz), column index bz * blocks[1] + by
    std::int64_t column_words = 0;

    // Bit bx of a block column's non-zero mask.
    static bool mask_bit(const std::uint64_t* mask, std::int64_t bx) { return (mask[bx >> 6] >> (bx & 63)) & 1u; }
    bool block_nonzero(std::int64_t bx, std::int64_t by, std::int64_t bz) const {
        return mask_bit(nonzero + (bz * blocks[1] + by) * column_words, bx);
    }
    // The 16 row words of block (bx, by, bz).
    const std::uint32_t* line(std::int64_t bx, std::int64_t by, std::int64_t bz) const {
        return rows + ((bz * blocks[1] + by) * blocks[0] + bx) * 16;
    }
    // Is cell (x, y, z) occupied? (Inside the grid.) Its bit alone, as the
    // renderer's SIMD test reads it.
    bool occupied(std::int64_t x, std::int64_t y, std::int64_t z) const {
        const std::int64_t bx = x / kBlockX, by = y / kBlockY, bz = z / kBlockZ;
        return (line(bx, by, bz)[(z % kBlockZ) * kBlockY + (y % kBlockY)] >> (x % kBlockX)) & 1u;
    }
};

}  // namespace kdskip::detail
