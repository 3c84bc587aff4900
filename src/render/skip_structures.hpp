// SPDX-License-Identifier: Apache-2.0
#pragma once
// Everything a ray caster reads besides the voxels, for one volume and the
// current TF: the TF tables (per sample step), the cell-mode tree (kdtree;
// hybrid on demand), the per-cell occupancy bits and block distances
// (hybrid, and int32 / float64 volumes, whose samples the bits gate), the
// macrocells (grid). kdskip::Renderer marches them on the CPU; GlRenderer
// uploads the same ones, so both renderers skip exactly the same samples.
#include <array>
#include <cstdint>
#include <memory>
#include <mutex>
#include <optional>
#include <string_view>
#include <vector>

#include "kdskip/builder.hpp"
#include "kdskip/render.hpp"
#include "occupancy/cell_bits.hpp"
#include "render/march.hpp"

namespace kdskip::detail {

class BlockDistance;
class CellOccupancy;
class ChannelOccupancy;
class Macrocells;

class SkipStructures {
public:
    // Once per volume (which must outlive this): the builder's prepare
    // (kdtree, hybrid, int32 / float64 volumes), or the macrocells' value
    // ranges (grid), and the volume's value range. Checks the volume's
    // dims, size and spacing for rendering. Nearest sampling (label volumes)
    // needs an integer volume whose values span at most kMaxLabelSpan; its
    // tables hold one entry per value.
    SkipStructures(const Volume& volume, Skip skip, int threads, std::string_view builder,
                   Sampling sampling = Sampling::Trilinear);
    // A multi-channel volume: 1 to kMaxChannels channels of the same dims,
    // type and spacing (check_channels), each with its own TF; a cell is
    // occupied where some channel's TF makes it so. (Copies of the
    // volumes, which share their voxels.) Trilinear sampling only.
    SkipStructures(std::vector<Volume> channels, Skip skip, int threads, std::string_view builder);
    ~SkipStructures();
    SkipStructures(const SkipStructures&) = delete;
    SkipStructures& operator=(const SkipStructures&) = delete;

    // Per TF: the default step's table and the structures of the mode. The
    // first form sets every channel's TF; the second one channel's, and
    // reclassifies only that channel. Every channel needs a TF before
    // render().
    void set_transfer_function(const TransferFunction& tf, const TreeParams& params);
    void set_transfer_function(int channel, const TransferFunction& tf, const TreeParams& params);
    bool has_transfer_function() const;
    const TransferFunction& transfer_function(int channel = 0) const;  // throws before it is set

    // The TF table of a channel for a sample step: the default step's is
    // made with the TF, another step's on first use; the last few stay until
    // the next TF.
    std::shared_ptr<const Classification> table(double step, int channel = 0) const;

    int channels() const { return int(channels_.size()); }
    const Volume& volume(int channel = 0) const { return channels_[std::size_t(channel)].volume; }
    Skip skip() const { return skip_; }
    Sampling sampling() const { return sampling_; }
    int threads() const { return threads_; }
    bool gate_by_bits() const { return gate_by_bits_; }
    // The occupancy bits (when blocks() is not null).
    CellBitsView bits() const;
    const BlockDistance* blocks() const { return blocks_.get(); }
    const Macrocells* grid() const { return grid_.get(); }
    // The tree of the current TF (kdtree, hybrid; empty otherwise); hybrid
    // splits it here, on first use after a TF change.
    const Tree& tree() const;
    std::int64_t boxes() const;
    // The boxes the rays visit (tree leaves, or visible macrocells) in
    // continuous voxel coordinates, lo then hi per axis.
    std::vector<std::array<double, 6>> box_list() const;
    // Their edges over an image rendered with `camera` (overlay.cpp).
    void draw_boxes(Image& image, const Camera& camera, const std::array<std::uint8_t, 4>& rgba) const;

    // The value range a channel's TF tables span: its volume's unless set.
    std::array<double, 2> value_range(int channel = 0) const;
    void set_value_range(double lo, double hi, int channel = 0);
    double prepare_ms() const { return prepare_ms_; }
    double build_ms() const { return build_ms_; }

private:
    struct Channel {
        Volume volume;
        std::unique_ptr<TransferFunction> tf;
        double data_lo = 0, data_hi = 0;
        // Tables of this TF, the default step's first, most recent last.
        mutable std::vector<std::shared_ptr<const Classification>> tables;
    };
    void prepare(std::string_view builder);
    void check_channel(int channel) const;
    Classification make_table(const Channel& ch, double step) const;
    // After channel `channel`'s TF changed: its tables, the occupancy and
    // the structures of the mode.
    void update(int channel, const TreeParams& params);

    std::vector<Channel> channels_;
    Skip skip_;
    Sampling sampling_;
    int threads_;
    bool gate_by_bits_ = false;
    std::unique_ptr<Builder> builder_;
    CellOccupancy* occupancy_ = nullptr;  // builder_'s bits, where the mode reads them (one channel)
    std::unique_ptr<ChannelOccupancy> channel_occupancy_;  // several channels: the union's bits and tree
    std::unique_ptr<BlockDistance> blocks_;
    std::unique_ptr<Macrocells> grid_;
    TreeParams tree_params_;
    std::int64_t visible_macrocells_ = 0;
    double prepare_ms_ = 0, build_ms_ = 0;
    // Hybrid: the tree is split from the bits only when asked for.
    mutable std::mutex tree_mutex_;
    mutable Tree tree_;
    mutable bool tree_pending_ = false;
    mutable std::mutex tables_mutex_;
};

// Sample indices are exact in float up to 2^24: the check of both renderers.
// (dims: the whole volume's, for a brick.)
void check_samples_per_ray(const Dims& d, const std::array<double, 3>& spacing, double step);

}  // namespace kdskip::detail
