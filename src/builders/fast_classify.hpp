// SPDX-License-Identifier: Apache-2.0
#pragma once
// The fast builder's classification, TF -> CellBitGrid, in two phases:
//  - prepare (once per volume and mode): per block of 32x4x4 cells the value
//    range of the voxels its cells touch (with the one-voxel overlap in cell
//    and label mode), per block column the range of its blocks; in label
//    mode on integer volumes also each block's set of labels;
//  - classify (per TF): per block an O(1) decision from that range and the
//    TF's closed visible bounds (label mode: O(its labels) from the labels'
//    visibility) -- zero, full or mixed -- and only mixed blocks read voxels,
//    32 cells at a time with SIMD (label mode: only those whose labels
//    changed visibility since the last classify).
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

// Label mode on an integer volume whose labels span at most kMaxLabelSpan
// values: per block the set of distinct labels its cells' corners hold, so
// that a TF decides a block in O(its labels), and a toggle of a few labels
// touches only the blocks that hold them. Labels are dense ids, value - first.
struct BlockLabels {
    static constexpr std::int64_t kMaxLabelSpan = std::int64_t{1} << 24;
    // More labels per block than this on average is no label volume (a
    // scan's noise: hundreds of values a block, 4 bytes each): the sets are
    // dropped and the ranges decide, exactly. So the sets add at most
    // (8 + 4 * 28) / 512 < 0.25 bytes per voxel (and the span's tables).
    static constexpr std::int64_t kMaxMeanLabelsPerBlock = 28;
    bool active = false;                 // false: blocks are decided by their ranges
    std::int64_t first = 0;              // the smallest label of the volume
    std::vector<std::int64_t> offsets;   // per block + 1: its labels are ids[offsets[b], offsets[b + 1])
    std::vector<std::uint32_t> ids;      // the blocks' labels, each block's sorted
    std::vector<std::uint32_t> present;  // the labels of the volume, sorted
    // Per label, of the last classify: visible, and changed since the one
    // before (every label counts as changed after prepare).
    std::vector<std::uint8_t> visible, changed;
    bool fresh = true;  // no classify since prepare: every block reads its voxels
    std::size_t bytes() const {
        return offsets.capacity() * sizeof(std::int64_t) + (ids.capacity() + present.capacity()) * sizeof(std::uint32_t) +
               visible.capacity() + changed.capacity();
    }
};

// The per-volume state of the classification.
struct BlockRanges {
    std::vector<std::byte> lo, hi;                // per block, in the volume's scalar type
    std::vector<std::uint8_t> has_nan;            // per block
    std::vector<std::byte> column_lo, column_hi;  // per block column, the volume's type: its blocks' range
    std::vector<std::uint8_t> state;              // per block: BlockState of its bits
    std::vector<std::uint8_t> read;               // per block: its voxels were read by the last classify
    BlockLabels labels;                           // label mode: the blocks' label sets
    std::size_t bytes() const {
        return lo.capacity() + hi.capacity() + has_nan.capacity() + column_lo.capacity() + column_hi.capacity() +
               state.capacity() + read.capacity() + labels.bytes();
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
