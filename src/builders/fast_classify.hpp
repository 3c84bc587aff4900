// SPDX-License-Identifier: Apache-2.0
#pragma once
// The fast builder's classification, TF -> CellBitGrid, in two phases:
//  - prepare (once per volume and mode): per block of 32x4x4 cells the value
//    range of the voxels its cells touch (with the one-voxel overlap in cell
//    mode), per block column the range of its blocks;
//  - classify (per TF): per block an O(1) decision from that range and the
//    TF's closed visible bounds -- zero, full or mixed -- and only mixed
//    blocks read voxels, 32 cells at a time with SIMD.
// Both are compiled for every SIMD target (fast_classify.cpp) and dispatched
// once per phase.
#include <cstddef>
#include <cstdint>
#include <vector>

#include "kdskip/transfer_function.hpp"
#include "kdskip/tree.hpp"
#include "kdskip/volume.hpp"
#include "occupancy/cell_bit_grid.hpp"

namespace kdskip::detail {

// What a block's bits hold now.
enum BlockState : std::uint8_t { kZero = 0, kFull = 1, kMixed = 2 };

// The per-volume state of the classification.
struct BlockRanges {
    std::vector<std::byte> lo, hi;                // per block, in the volume's scalar type
    std::vector<std::uint8_t> has_nan;            // per block
    std::vector<std::byte> column_lo, column_hi;  // per block column, the volume's type: its blocks' range
    std::vector<std::uint8_t> state;              // per block: BlockState of its bits
    std::size_t bytes() const {
        return lo.capacity() + hi.capacity() + has_nan.capacity() + column_lo.capacity() + column_hi.capacity() +
               state.capacity();
    }
};

struct Classified {
    std::int64_t occupied = 0;
    Box root;                // tight box of the whole grid
    // The result of two sets of block columns. (Here, not in the per-target
    // code, so that the baseline parallel_reduce inlines it.)
    friend Classified operator+(const Classified& a, const Classified& b) {
        return Classified{a.occupied + b.occupied, box_union(a.root, b.root)};
    }
};

// Fills `ranges` for `volume` on the blocks of `grid` (reset to the volume's
// grid in `mode`), with `threads` threads; every block state kZero.
void prepare_block_ranges(const Volume& volume, Mode mode, const CellBitGrid& grid, int threads, BlockRanges& ranges);

// TF -> bits: decides every block, writes the bits and non-zero masks of
// those whose state changed, reads the voxels of mixed ones. `mixed_lists`:
// one scratch list per thread. Returns the occupied cell count and the tight
// box of the grid (the root).
//
// With `previous` (the TF the grid's bits are of now), only the blocks whose
// value range overlaps changed_bounds(previous, tf) (occupancy/bounds.hpp)
// are decided again: the others keep their state and bits, which are the
// same under both, and the count and box returned are then of the blocks
// decided only. With `touched` (resized to one byte per block): 1 for the
// blocks whose bits may have changed (state changed, or read again), else 0.
Classified classify_blocks(const Volume& volume, Mode mode, const TransferFunction& tf, int threads,
                           BlockRanges& ranges, CellBitGrid& grid, std::vector<std::vector<std::int32_t>>& mixed_lists,
                           const TransferFunction* previous = nullptr, std::vector<std::uint8_t>* touched = nullptr);

}  // namespace kdskip::detail
