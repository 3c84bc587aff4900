// SPDX-License-Identifier: Apache-2.0
#include "builders/fast.hpp"

#include "builders/fast_tuning.hpp"
#include "kdskip/error.hpp"
#include "util/timer.hpp"

namespace kdskip::detail {

FastBuilder::FastBuilder(int threads) : Builder(threads), mixed_lists_(std::size_t(threads)), splitter_(threads) {}

void FastBuilder::do_prepare() {
    grid_.reset(grid_dims(volume_->dims(), mode_));
    rebuild_threads_ = volume_->voxel_count() < fast_tuning::kMinVoxelsForThreads ? 1 : threads_;
    for (auto& list : mixed_lists_) list.reserve(std::size_t(grid_.blocks()[0]));
    prepare_block_ranges(*volume_, mode_, grid_, threads_, ranges_);
}

Tree FastBuilder::do_build(const TransferFunction& tf, const TreeParams& params) {
    Tree tree;
    const auto& cells = grid_.cells();
    tree.grid_dims = cells;
    Stopwatch watch;
    if (cells[0] == 0 || cells[1] == 0 || cells[2] == 0) {
        times_.classify = watch.lap();
        return tree;
    }
    const Classified c = classify_blocks(*volume_, mode_, tf, rebuild_threads_, ranges_, grid_, mixed_lists_);
    classified_ = c;
    tree.occupied = c.occupied;
    times_.classify = watch.lap();
    times_.index = watch.lap();  // the bit grid is the index: nothing more to build
    if (tree.occupied == 0) {
        times_.split = watch.lap();
        return tree;
    }
    splitter_.build(grid_, c.root, params, rebuild_threads_, tree);
    times_.split = watch.lap();
    return tree;
}

std::int64_t FastBuilder::classify(const TransferFunction& tf) {
    if (!volume_) throw Error("builder: classify() before prepare()");
    const auto& cells = grid_.cells();
    classified_ = {};
    if (cells[0] == 0 || cells[1] == 0 || cells[2] == 0) return 0;
    classified_ = classify_blocks(*volume_, mode_, tf, rebuild_threads_, ranges_, grid_, mixed_lists_);
    return classified_.occupied;
}

Tree FastBuilder::tree_from_bits(const TransferFunction& tf, const TreeParams& params) {
    if (!volume_) throw Error("builder: tree_from_bits() before prepare()");
    check_params(params);
    Tree tree;
    tree.grid_dims = grid_.cells();
    tree.occupied = classified_.occupied;
    if (tree.occupied > 0) splitter_.build(grid_, classified_.root, params, rebuild_threads_, tree);
    tree.built_with = {mode_, params, tf.visible_set_hash(), volume_->dims(), volume_->type()};
    return tree;
}

std::optional<ClassifiedBlocks> FastBuilder::classified_blocks() const {
    ClassifiedBlocks out;
    out.block_cells = {CellBitGrid::kBlockX, CellBitGrid::kBlockY, CellBitGrid::kBlockZ};
    out.blocks = grid_.blocks();
    out.threads = rebuild_threads_;
    out.classified.resize(ranges_.state.size());
    for (std::size_t b = 0; b < ranges_.read.size(); ++b) out.classified[b] = ranges_.read[b] != 0;
    return out;
}

std::size_t FastBuilder::aux_bytes() const { return ranges_.bytes() + grid_.bytes(); }

}  // namespace kdskip::detail
