// SPDX-License-Identifier: Apache-2.0
#pragma once
// ChannelOccupancy (occupancy/channel_occupancy.hpp) on the fast builder's
// machinery: per channel its block ranges and its own CellBitGrid,
// classified by classify_blocks as the fast builder does, but against the
// channel's previous TF: only blocks whose value range holds a value where
// the two TFs' visible bounds differ are decided again (a drag of one
// opacity point moves one bound a few values). The union is one more grid,
// OR-ed over the channels block by block only where the channel's bits may
// have changed (a block decided again that is, or was, mixed, or whose
// state changed: one zero before and after, or full before and after,
// leaves the union as it was), with exact non-zero masks and per block
// column its count and tight box, and so the root box and occupied count
// the LevelSplitter needs. A TF edit costs what it changes: one channel's
// blocks in the changed value range, and their OR, not C classifies.
#include <cstdint>
#include <optional>
#include <vector>

#include "builders/fast_classify.hpp"
#include "builders/fast_split.hpp"
#include "kdskip/builder.hpp"
#include "occupancy/cell_bit_grid.hpp"
#include "occupancy/channel_occupancy.hpp"

namespace kdskip::detail {

class ChannelUnion final : public ChannelOccupancy {
public:
    ChannelUnion(std::vector<const Volume*> channels, Mode mode, int threads);
    int channels() const override { return int(channels_.size()); }
    std::int64_t classify(int channel, const TransferFunction& tf) override;
    CellBitsView cell_bits() const override { return union_.view(); }
    Tree tree_from_bits(const TreeParams& params) override;
    PhaseTimes last_times() const override { return times_; }
    std::size_t aux_bytes() const override;

    // One channel's own state: what FastBuilder holds for its one volume.
    struct Channel {
        const Volume* volume = nullptr;
        CellBitGrid grid;
        BlockRanges ranges;
        std::optional<TransferFunction> tf;  // its bits' (none: never classified, all zero)
    };

private:
    std::vector<Channel> channels_;
    Mode mode_;
    int threads_ = 1, rebuild_threads_ = 1;
    CellBitGrid union_;
    std::vector<std::uint8_t> touched_;           // the reclassified channel's blocks whose bits may have changed (scratch)
    std::vector<std::int64_t> column_occupied_;   // per block column of the union: its occupied cells
    std::vector<Box> column_box_;                 // ... and their tight box
    Classified classified_;                       // the union's: count and root box
    std::vector<std::vector<std::int32_t>> mixed_lists_;  // per thread (scratch of classify_blocks)
    LevelSplitter splitter_;
    PhaseTimes times_;
};

// The union's update after a channel was reclassified (`touched`: its blocks
// whose bits may have changed, classify_blocks'): ORs again over `channels`
// every touched block, recounts the block columns that hold one, and returns
// the union's occupied count and root box from the per-column ones.
Classified merge_channel(const std::vector<ChannelUnion::Channel>& channels, const std::vector<std::uint8_t>& touched,
                         int threads, CellBitGrid& out,
                         std::vector<std::int64_t>& column_occupied, std::vector<Box>& column_box);

}  // namespace kdskip::detail
