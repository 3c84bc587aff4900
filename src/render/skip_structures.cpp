// SPDX-License-Identifier: Apache-2.0
#include "render/skip_structures.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "kdskip/error.hpp"
#include "occupancy/cell_occupancy.hpp"
#include "occupancy/channel_occupancy.hpp"
#include "render/empty_space.hpp"
#include "render/macrocells.hpp"
#include "util/simd.hpp"
#include "util/timer.hpp"

namespace kdskip::detail {

namespace {
// Tables of other steps than the default kept per TF: a viewer's coarse and
// full frames, a study's few steps.
constexpr std::size_t kTablesKept = 4;
}  // namespace

void check_samples_per_ray(const Dims& d, const std::array<double, 3>& sp, double step) {
    const double diagonal = std::hypot(double(d[0] - 1) * sp[0], double(d[1] - 1) * sp[1], double(d[2] - 1) * sp[2]);
    if (diagonal / (step * std::min({sp[0], sp[1], sp[2]})) > double(1 << 23))
        throw Error("step too small for this volume: more than 2^23 samples per ray");
}

SkipStructures::SkipStructures(const Volume& volume, Skip skip, int threads, std::string_view builder,
                               Sampling sampling)
    : skip_(skip), sampling_(sampling), threads_(threads) {
    channels_.push_back(Channel{volume});
    prepare(builder);
}

SkipStructures::SkipStructures(std::vector<Volume> channels, Skip skip, int threads, std::string_view builder)
    : skip_(skip), sampling_(Sampling::Trilinear), threads_(threads) {
    check_channels(channels);
    for (Volume& v : channels) channels_.push_back(Channel{std::move(v)});
    prepare(builder);
}

void SkipStructures::prepare(std::string_view builder) {
    const Volume& volume = channels_.front().volume;
    check_threads(threads_);
    for (auto n : volume.dims()) {
        if (n < 2) throw Error("rendering needs at least 2 voxels on every axis");
        if (n > kMaxRenderExtent)
            throw Error("rendering supports at most " + std::to_string(kMaxRenderExtent) +
                        " voxels per axis (sample positions are floats), got " + std::to_string(n));
    }
    if (volume.voxel_count() > (std::int64_t{1} << 30)) throw Error("rendering supports volumes of up to 2^30 voxels");
    check_spacing(volume.spacing(), "render");
    // KDSKIP_SIMD is read here, outside any parallel region: a bad value
    // throws to the caller instead of out of a pool worker.
    simd::init();
    Stopwatch clock;
    // Each channel's value range: the span of its TF tables (NaN ignored; lo
    // > hi when every voxel is NaN), scanned once per volume.
    for (Channel& ch : channels_) {
        const auto range = kdskip::value_range(ch.volume);
        ch.data_lo = range ? (*range)[0] : std::numeric_limits<double>::infinity();
        ch.data_hi = range ? (*range)[1] : -std::numeric_limits<double>::infinity();
    }
    if (sampling_ == Sampling::Nearest) check_label_volume(volume.type(), channels_[0].data_lo, channels_[0].data_hi);
    // int32 and float64 values are rounded to float for sampling, so the
    // occupancy bits gate every sample (see march.hpp); they need the bits
    // whatever the mode. (Nearest sampling looks ids up as integers: nothing
    // is rounded.)
    gate_by_bits_ = sampling_ == Sampling::Trilinear &&
                    (volume.type() == ScalarType::Int32 || volume.type() == ScalarType::Float64);
    const Mode mode = render_mode(sampling_);
    if (skip_ == Skip::KdTree || skip_ == Skip::Hybrid || gate_by_bits_) {
        const bool needs_bits = skip_ == Skip::Hybrid || gate_by_bits_;
        if (channels() > 1) {
            // The union of the channels' occupancy comes from the fast
            // builder's classification, channel by channel.
            if (builder != kDefaultBuilder)
                throw Error("multi-channel volumes are classified by the " + std::string(kDefaultBuilder) +
                            " builder, not \"" + std::string(builder) + "\"");
            std::vector<const Volume*> volumes;
            for (const Channel& ch : channels_) volumes.push_back(&ch.volume);
            channel_occupancy_ = make_channel_occupancy(volumes, mode, threads_);
        } else {
            builder_ = make_builder(builder, threads_);
            if (needs_bits) {
                occupancy_ = builder_->cell_occupancy();
                if (!occupancy_)
                    throw Error(std::string(skip_ == Skip::Hybrid ? "skip hybrid" : "rendering int32 or float64 volumes") +
                                " needs the " + std::string(kDefaultBuilder) +
                                " builder (its per-cell occupancy bits), not \"" + std::string(builder) + "\"");
            }
            builder_->prepare(volume, mode);
        }
        if (needs_bits) blocks_ = std::make_unique<BlockDistance>();
    }
    if (skip_ == Skip::Grid) {
        std::vector<Volume> volumes;
        for (const Channel& ch : channels_) volumes.push_back(ch.volume);
        grid_ = std::make_unique<Macrocells>(volumes, threads_);
    }
    prepare_ms_ = clock.ms();
}

SkipStructures::~SkipStructures() = default;

void SkipStructures::check_channel(int channel) const {
    if (channel < 0 || channel >= channels())
        throw Error("channel " + std::to_string(channel) + " of a volume of " + std::to_string(channels()) +
                    (channels() == 1 ? " channel" : " channels"));
}

std::array<double, 2> SkipStructures::value_range(int channel) const {
    check_channel(channel);
    return {channels_[std::size_t(channel)].data_lo, channels_[std::size_t(channel)].data_hi};
}

void SkipStructures::set_value_range(double lo, double hi, int channel) {
    check_channel(channel);
    Channel& ch = channels_[std::size_t(channel)];
    if (sampling_ == Sampling::Nearest) check_label_volume(ch.volume.type(), lo, hi);
    ch.data_lo = lo;
    ch.data_hi = hi;
    // The tables span the range: those of the current TF are made again.
    if (ch.tf) {
        auto table = std::make_shared<const Classification>(make_table(ch, RenderOptions{}.step));
        const std::lock_guard lock(tables_mutex_);
        ch.tables.assign(1, std::move(table));
    }
}

Classification SkipStructures::make_table(const Channel& ch, double step) const {
    return sampling_ == Sampling::Nearest ? make_label_classification(*ch.tf, ch.data_lo, ch.data_hi, step, threads_)
                                          : make_classification(*ch.tf, ch.data_lo, ch.data_hi, step, threads_);
}

void SkipStructures::set_transfer_function(const TransferFunction& tf, const TreeParams& params) {
    check_params(params);
    for (int c = 0; c < channels(); ++c) channels_[std::size_t(c)].tf = std::make_unique<TransferFunction>(tf);
    update(-1, params);
}

void SkipStructures::set_transfer_function(int channel, const TransferFunction& tf, const TreeParams& params) {
    check_channel(channel);
    check_params(params);
    channels_[std::size_t(channel)].tf = std::make_unique<TransferFunction>(tf);
    update(channel, params);
}

void SkipStructures::update(int channel, const TreeParams& params) {
    Stopwatch clock;
    const bool all = channel < 0;
    for (int c = 0; c < channels(); ++c) {
        if (!all && c != channel) continue;
        Channel& ch = channels_[std::size_t(c)];
        auto table = std::make_shared<const Classification>(make_table(ch, RenderOptions{}.step));
        const std::lock_guard lock(tables_mutex_);
        ch.tables.assign(1, std::move(table));
    }
    {
        const std::lock_guard lock(tree_mutex_);
        tree_ = Tree{};
        tree_params_ = params;
        tree_pending_ = false;
        if (channel_occupancy_) {
            // Only the channels whose TF changed are classified again (a
            // channel without a TF yet counts as empty).
            for (int c = 0; c < channels(); ++c)
                if ((all || c == channel) && channels_[std::size_t(c)].tf)
                    channel_occupancy_->classify(c, *channels_[std::size_t(c)].tf);
            if (skip_ == Skip::KdTree) tree_ = channel_occupancy_->tree_from_bits(params);
            tree_pending_ = skip_ == Skip::Hybrid;
        } else if (skip_ == Skip::KdTree) {
            tree_ = builder_->build(*channels_[0].tf, params);
        } else if (occupancy_) {  // hybrid, or only the bits (int32 / float64 volumes): the tree waits
            occupancy_->classify(*channels_[0].tf);
            tree_pending_ = skip_ == Skip::Hybrid;
        }
    }
    if (blocks_) blocks_->build(bits(), threads_);
    if (grid_) {
        std::vector<const TransferFunction*> tfs;
        for (const Channel& ch : channels_) tfs.push_back(ch.tf.get());
        visible_macrocells_ = grid_->set_transfer_functions(tfs, threads_);
    }
    build_ms_ = clock.ms();
}

bool SkipStructures::has_transfer_function() const {
    for (const Channel& ch : channels_)
        if (!ch.tf) return false;
    return true;
}

const TransferFunction& SkipStructures::transfer_function(int channel) const {
    check_channel(channel);
    const Channel& ch = channels_[std::size_t(channel)];
    if (!ch.tf)
        throw Error(channels() == 1 ? std::string("renderer: set_transfer_function() must come before render()")
                                    : "renderer: channel " + std::to_string(channel) +
                                          " has no transfer function yet (set_transfer_function before render())");
    return *ch.tf;
}

std::shared_ptr<const Classification> SkipStructures::table(double step, int channel) const {
    transfer_function(channel);  // (throws before the channel has a TF)
    const Channel& ch = channels_[std::size_t(channel)];
    {
        const std::lock_guard lock(tables_mutex_);
        for (const auto& t : ch.tables)
            if (t->step == step) return t;
    }
    // Made outside the lock (it is parallel); a frame racing for the same
    // step at worst makes it twice.
    auto made = std::make_shared<const Classification>(make_table(ch, step));
    const std::lock_guard lock(tables_mutex_);
    // The default step's table (first) stays; the oldest other one goes.
    if (ch.tables.size() > kTablesKept) ch.tables.erase(ch.tables.begin() + 1);
    ch.tables.push_back(made);
    return made;
}

CellBitsView SkipStructures::bits() const {
    if (!blocks_) return CellBitsView{};
    return channel_occupancy_ ? channel_occupancy_->cell_bits() : occupancy_->cell_bits();
}

const Tree& SkipStructures::tree() const {
    const std::lock_guard lock(tree_mutex_);
    if (tree_pending_) {
        tree_ = channel_occupancy_ ? channel_occupancy_->tree_from_bits(tree_params_)
                                   : occupancy_->tree_from_bits(*channels_[0].tf, tree_params_);
        tree_pending_ = false;
    }
    return tree_;
}

std::int64_t SkipStructures::boxes() const {
    if (skip_ == Skip::KdTree || skip_ == Skip::Hybrid) return std::int64_t(tree().leaves.size());
    if (skip_ == Skip::Grid) return visible_macrocells_;
    return 0;
}

std::vector<std::array<double, 6>> SkipStructures::box_list() const {
    std::vector<std::array<double, 6>> out;
    if (skip_ == Skip::KdTree || skip_ == Skip::Hybrid)
        for (const Box& b : tree().leaves)
            out.push_back({double(b.lo[0]), double(b.lo[1]), double(b.lo[2]), double(b.hi[0]), double(b.hi[1]),
                           double(b.hi[2])});
    if (skip_ == Skip::Grid)
        for (std::int64_t m = 0; m < grid_->count(); ++m)
            if (grid_->visible(m)) {
                const auto b = grid_->bounds(m);
                out.push_back({b[0][0], b[0][1], b[0][2], b[1][0], b[1][1], b[1][2]});
            }
    return out;
}

}  // namespace kdskip::detail
