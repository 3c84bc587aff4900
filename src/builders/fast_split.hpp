// SPDX-License-Identifier: Apache-2.0
#pragma once
// The fast builder's split: the tree of the occupied cells of a CellBitGrid,
// built level by level. For each node one sweep over its non-empty blocks
// gives the occupied rectangle of every slice along the split axis -- each
// block's line is masked to the node and OR-reduced per y and per z in a few
// SIMD operations; prefix and suffix unions of the slices give the tight
// children of every candidate plane at once. All nodes of a level are swept
// together by all threads, large nodes cut into shares of block layers.
// Compiled for every SIMD target (fast_split.cpp), dispatched once a build.
#include <cstdint>
#include <deque>
#include <vector>

#include "kdskip/tree.hpp"
#include "occupancy/cell_bit_grid.hpp"

namespace kdskip::detail {

class LevelSplitter {
public:
    explicit LevelSplitter(int threads) : arenas_(std::size_t(threads)) {}

    // Appends to tree.nodes / tree.leaves (empty before) the tree of the
    // occupied cells of `grid`, whose tight box is `root` (not empty), with
    // up to `threads` threads (at most the constructor's).
    void build(const CellBitGrid& grid, const Box& root, const TreeParams& params, int threads, Tree& tree);

    // Everything below is the per-target code's working state (public for
    // it, not for callers): kept across builds, so that a rebuild allocates
    // little once warm.
    struct TmpNode {
        Box box;
        std::int32_t axis = -1, split = 0;
        TmpNode* child[2] = {nullptr, nullptr};
    };
    static constexpr std::int32_t kPad = 4;  // slack entries on both sides of the sweep's per-y / per-z runs
    // Buffers of the split sweep, one per (node of a level, thread), reused
    // across levels and builds. The per-y and per-z runs have kPad slack
    // entries before and after each run, so a whole block's 4 rows can be
    // OR-ed in at once even where the node's face cuts the block.
    struct Scratch {
        std::vector<std::uint32_t> by_y, by_z;  // OR of rows per y / per z, a run per word of x
        // Before by_z: per z its 4 rows (y mod 4) OR-ed apart, 4 words per
        // by_z entry, so that a block ORs in its whole line as it is (no
        // shuffles); reduced to by_z once per sweep.
        std::vector<std::uint32_t> z_rows;
        std::vector<std::int32_t> lo_a, hi_a;   // per y (or z): range of the other axis
        std::vector<Box> slices, lower, upper;  // per slice; per plane
    };
    struct Sweep {
        TmpNode* node;
        int axis;
    };
    struct Share {  // block layers [bz_begin, bz_end) of a sweep
        std::int32_t sweep, bz_begin, bz_end;
    };
    std::vector<TmpNode*> level;
    std::vector<Sweep> sweeps;
    std::vector<Share> shares;
    std::vector<Scratch> scratch;            // per (sweep, thread) of a level
    std::vector<std::uint8_t> scratch_used;  // which of them a thread began this level

    TmpNode* new_node(const Box& b, int thread) {
        auto& arena = arenas_[std::size_t(thread)];
        arena.emplace_back();
        arena.back().box = b;
        return &arena.back();
    }

private:
    std::int32_t emit(const TmpNode* n, Tree& tree) const;
    std::vector<std::deque<TmpNode>> arenas_;  // per thread
};

}  // namespace kdskip::detail
