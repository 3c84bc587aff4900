// SPDX-License-Identifier: Apache-2.0
// The occupancy of a multi-channel volume (channels.hpp): the union's
// update, compiled once per SIMD target by hwy/foreach_target.h, and the
// object around it.
#undef HWY_TARGET_INCLUDE
#define HWY_TARGET_INCLUDE "builders/channels.cpp"
#include <hwy/foreach_target.h>  // IWYU pragma: keep

#include <hwy/highway.h>

#include <array>
#include <functional>

#include "builders/channels.hpp"
#include "occupancy/cell_bit_grid-inl.h"
#include "util/parallel.hpp"

HWY_BEFORE_NAMESPACE();
namespace kdskip::HWY_NAMESPACE {

using detail::CellBitGrid;
using detail::Classified;

Classified MergeChannel(const std::vector<detail::ChannelUnion::Channel>& channels,
                        const std::vector<std::uint8_t>& touched, int threads, CellBitGrid& out,
                        std::vector<std::int64_t>& column_occupied, std::vector<Box>& column_box) {
    const auto blocks = out.blocks();
    const std::size_t n = channels.size();
    return par::parallel_reduce<Classified>(
        0, out.columns(), threads, Classified{},
        [&](std::int64_t column) {
            const std::size_t first = std::size_t(column * blocks[0]);
            std::array<const CellBitGrid::Block*, kMaxChannels> in{};
            for (std::size_t c = 0; c < n; ++c) in[c] = channels[c].grid.column_blocks(column);
            CellBitGrid::Block* line = out.column_blocks(column);
            bool dirty = false;
            for (std::int64_t bx = 0; bx < blocks[0]; ++bx) {
                if (!touched[first + std::size_t(bx)]) continue;  // the channel's line as it was: the union's too
                dirty = true;
                const LineTag d;
                auto any = hn::Zero(d);
                for (std::size_t j = 0; j < CellBitGrid::kRows; j += hn::MaxLanes(d)) {
                    auto v = hn::Load(d, in[0][bx].rows + j);
                    for (std::size_t c = 1; c < n; ++c) v = hn::Or(v, hn::Load(d, in[c][bx].rows + j));
                    hn::Store(v, d, line[bx].rows + j);
                    any = hn::Or(any, v);
                }
                out.set_nonzero(column, bx, !hn::AllTrue(d, hn::Eq(any, hn::Zero(d))));
            }
            if (dirty) {
                std::int64_t occupied = 0;
                Box box = kEmptyBox;
                const std::int64_t by = column % blocks[1], bz = column / blocks[1];
                CellBitGrid::for_each_nonzero(out.column_mask(column), 0, blocks[0] - 1, [&](std::int64_t bx) {
                    box = box_union(box, block_box(line[bx], bx, by, bz, occupied));
                });
                column_occupied[std::size_t(column)] = occupied;
                column_box[std::size_t(column)] = box;
            }
            return Classified{column_occupied[std::size_t(column)], column_box[std::size_t(column)]};
        },
        std::plus<Classified>(), par::grain_for(out.columns(), threads));
}

}  // namespace kdskip::HWY_NAMESPACE
HWY_AFTER_NAMESPACE();

#if HWY_ONCE
#include "builders/fast_tuning.hpp"
#include "kdskip/error.hpp"
#include "kdskip/io.hpp"
#include "util/simd.hpp"
#include "util/timer.hpp"

namespace kdskip {
HWY_EXPORT(MergeChannel);

namespace detail {

Classified merge_channel(const std::vector<ChannelUnion::Channel>& channels, const std::vector<std::uint8_t>& touched,
                         int threads, CellBitGrid& out, std::vector<std::int64_t>& column_occupied,
                         std::vector<Box>& column_box) {
    simd::init();
    return HWY_DYNAMIC_DISPATCH(MergeChannel)(channels, touched, threads, out, column_occupied, column_box);
}

ChannelUnion::ChannelUnion(std::vector<const Volume*> channels, Mode mode, int threads)
    : mode_(mode), threads_(threads), mixed_lists_(std::size_t(threads)), splitter_(threads) {
    check_channels(channels);
    if (mode == Mode::Label) throw Error(ErrorCode::Unsupported, "channels: label mode is not supported (cell or voxel)");
    const Volume& first = *channels.front();
    if (first.empty()) throw Error("channels: empty volume");
    Stopwatch watch;
    const auto cells = grid_dims(first.dims(), mode);
    rebuild_threads_ = first.voxel_count() < fast_tuning::kMinVoxelsForThreads ? 1 : threads;
    channels_.resize(channels.size());
    for (std::size_t c = 0; c < channels.size(); ++c) {
        Channel& ch = channels_[c];
        ch.volume = channels[c];
        ch.grid.reset(cells);
        prepare_block_ranges(*ch.volume, mode, ch.grid, threads, ch.ranges);
    }
    union_.reset(cells);
    for (auto& list : mixed_lists_) list.reserve(std::size_t(union_.blocks()[0]));
    column_occupied_.assign(std::size_t(union_.columns()), 0);
    column_box_.assign(std::size_t(union_.columns()), kEmptyBox);
    times_.prepare = watch.ms();
}

std::int64_t ChannelUnion::classify(int channel, const TransferFunction& tf) {
    if (channel < 0 || channel >= channels())
        throw Error("channels: channel " + std::to_string(channel) + " of " + std::to_string(channels()) +
                    " (0 to " + std::to_string(channels() - 1) + ")");
    times_ = {.prepare = times_.prepare};
    const auto& cells = union_.cells();
    if (cells[0] == 0 || cells[1] == 0 || cells[2] == 0) return 0;
    Channel& ch = channels_[std::size_t(channel)];
    Stopwatch watch;
    classify_blocks(*ch.volume, mode_, tf, rebuild_threads_, ch.ranges, ch.grid, mixed_lists_,
                    ch.tf ? &*ch.tf : nullptr, &touched_);
    ch.tf = tf;
    times_.classify = watch.lap();
    classified_ = merge_channel(channels_, touched_, rebuild_threads_, union_, column_occupied_, column_box_);
    times_.index = watch.lap();
    times_.total = times_.classify + times_.index;
    return classified_.occupied;
}

Tree ChannelUnion::tree_from_bits(const TreeParams& params) {
    check_params(params);
    Stopwatch watch;
    Tree tree;
    tree.grid_dims = union_.cells();
    tree.occupied = classified_.occupied;
    if (tree.occupied > 0) splitter_.build(union_, classified_.root, params, rebuild_threads_, tree);
    const Volume& first = *channels_.front().volume;
    tree.built_with = {mode_, params, 0, first.dims(), first.type()};
    times_.split = watch.ms();
    times_.total = times_.classify + times_.index + times_.split;
    return tree;
}

std::size_t ChannelUnion::aux_bytes() const {
    std::size_t bytes = union_.bytes() + touched_.capacity() + column_occupied_.capacity() * sizeof(std::int64_t) +
                        column_box_.capacity() * sizeof(Box);
    for (const Channel& ch : channels_) bytes += ch.ranges.bytes() + ch.grid.bytes();
    return bytes;
}

std::unique_ptr<ChannelOccupancy> make_channel_occupancy(std::vector<const Volume*> channels, Mode mode, int threads) {
    check_threads(threads);
    return std::make_unique<ChannelUnion>(std::move(channels), mode, threads);
}

}  // namespace detail
}  // namespace kdskip
#endif  // HWY_ONCE
