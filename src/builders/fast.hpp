// SPDX-License-Identifier: Apache-2.0
#pragma once
// `fast`: the rebuild after a TF edit, done at memory speed or better. Its
// parts, by concern:
//  - occupancy/cell_bit_grid.hpp: the 1-bit-per-cell grid, block by block
//    (one 64-byte line per 32x4x4 cells), with per-column non-zero masks;
//  - builders/fast_classify.hpp: prepare (per-block value ranges, once per
//    volume) and classify (TF -> bits, reading only mixed blocks' voxels);
//  - builders/fast_split.hpp: the tree, level by level, from sweeps of the
//    bit grid;
//  - builders/fast_tuning.hpp: the measured thresholds;
// each phase compiled for every SIMD target and dispatched once per phase.
// Auxiliary memory: 1 bit per cell and about 10 bytes per 512-cell block.
#include <cstdint>
#include <vector>

#include "builders/fast_classify.hpp"
#include "builders/fast_split.hpp"
#include "kdskip/builder.hpp"
#include "occupancy/cell_bit_grid.hpp"
#include "occupancy/cell_bits.hpp"
#include "occupancy/cell_occupancy.hpp"

namespace kdskip::detail {

class FastBuilder final : public Builder, public CellOccupancy {
public:
    explicit FastBuilder(int threads);
    std::string_view name() const override { return "fast"; }
    std::size_t aux_bytes() const override;
    std::optional<ClassifiedBlocks> classified_blocks() const override;
    CellOccupancy* cell_occupancy() override { return this; }

    // The occupancy of the last build, one bit per cell (valid until the
    // next build or prepare; in cell and label mode: the cells of the renderer).
    CellBitsView cell_bits() const override { return grid_.view(); }

    // Only the occupancy of build(tf, ...) -- the bits of cell_bits() --
    // without the tree (what the renderer's hybrid marching reads). Requires
    // prepare(). Returns the occupied cells.
    std::int64_t classify(const TransferFunction& tf) override;
    // The tree build(tf, params) returns, split from the bits of the last
    // classify(tf) (which must have been for this tf) without classifying
    // again; leaves the bits as they are.
    Tree tree_from_bits(const TransferFunction& tf, const TreeParams& params) override;

private:
    void do_prepare() override;
    Tree do_build(const TransferFunction& tf, const TreeParams& params) override;

    CellBitGrid grid_;
    BlockRanges ranges_;
    int rebuild_threads_ = 1;  // threads of a rebuild (1 for tiny volumes)
    std::vector<std::vector<std::int32_t>> mixed_lists_;  // per thread: a column's mixed blocks (scratch)
    LevelSplitter splitter_;
    Classified classified_;  // of the last classify()
};

}  // namespace kdskip::detail
