// SPDX-License-Identifier: Apache-2.0
#include "render/skip_structures.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "kdskip/error.hpp"
#include "occupancy/cell_occupancy.hpp"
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
    : volume_(&volume), skip_(skip), sampling_(sampling), threads_(threads) {
    check_threads(threads);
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
    // The volume's value range: the span of the TF tables (NaN ignored; lo >
    // hi when every voxel is NaN), scanned once per volume.
    const auto range = kdskip::value_range(volume);
    data_lo_ = range ? (*range)[0] : std::numeric_limits<double>::infinity();
    data_hi_ = range ? (*range)[1] : -std::numeric_limits<double>::infinity();
    if (sampling == Sampling::Nearest) check_label_volume(volume.type(), data_lo_, data_hi_);
    // int32 and float64 values are rounded to float for sampling, so the
    // occupancy bits gate every sample (see march.hpp); they need the bits
    // whatever the mode.
    // (Nearest sampling looks ids up as integers: nothing is rounded.)
    gate_by_bits_ = sampling == Sampling::Trilinear &&
                    (volume.type() == ScalarType::Int32 || volume.type() == ScalarType::Float64);
    if (skip == Skip::KdTree || skip == Skip::Hybrid || gate_by_bits_) {
        const bool needs_bits = skip == Skip::Hybrid || gate_by_bits_;
        builder_ = make_builder(builder, threads);
        if (needs_bits) {
            occupancy_ = builder_->cell_occupancy();
            if (!occupancy_)
                throw Error(std::string(skip == Skip::Hybrid ? "skip hybrid" : "rendering int32 or float64 volumes") +
                            " needs the " + std::string(kDefaultBuilder) +
                            " builder (its per-cell occupancy bits), not \"" + std::string(builder) + "\"");
            blocks_ = std::make_unique<BlockDistance>();
        }
        builder_->prepare(volume, render_mode(sampling));
    }
    if (skip == Skip::Grid) grid_ = std::make_unique<Macrocells>(volume, threads);
    prepare_ms_ = clock.ms();
}

SkipStructures::~SkipStructures() = default;

void SkipStructures::set_value_range(double lo, double hi) {
    if (sampling_ == Sampling::Nearest) check_label_volume(volume_->type(), lo, hi);
    data_lo_ = lo;
    data_hi_ = hi;
    // The tables span the range: those of the current TF are made again.
    if (tf_) {
        const std::lock_guard lock(tables_mutex_);
        tables_.clear();
        tables_.push_back(std::make_shared<const Classification>(
            make_table(*tf_, RenderOptions{}.step)));
    }
}

void SkipStructures::set_transfer_function(const TransferFunction& tf, const TreeParams& params) {
    Stopwatch clock;
    check_params(params);
    tf_ = std::make_unique<TransferFunction>(tf);
    {
        const std::lock_guard lock(tables_mutex_);
        tables_.clear();
        tables_.push_back(std::make_shared<const Classification>(
            make_table(tf, RenderOptions{}.step)));
    }
    {
        const std::lock_guard lock(tree_mutex_);
        tree_ = Tree{};
        tree_params_ = params;
        tree_pending_ = false;
        if (skip_ == Skip::KdTree) {
            tree_ = builder_->build(tf, params);
        } else if (occupancy_) {  // hybrid, or only the bits (int32 / float64 volumes): the tree waits
            occupancy_->classify(tf);
            tree_pending_ = skip_ == Skip::Hybrid;
        }
    }
    if (blocks_) blocks_->build(occupancy_->cell_bits(), threads_);
    if (grid_) visible_macrocells_ = grid_->set_transfer_function(tf, threads_);
    build_ms_ = clock.ms();
}

Classification SkipStructures::make_table(const TransferFunction& tf, double step) const {
    return sampling_ == Sampling::Nearest ? make_label_classification(tf, data_lo_, data_hi_, step, threads_)
                                          : make_classification(tf, data_lo_, data_hi_, step, threads_);
}

const TransferFunction& SkipStructures::transfer_function() const {
    if (!tf_) throw Error("renderer: set_transfer_function() must come before render()");
    return *tf_;
}

std::shared_ptr<const Classification> SkipStructures::table(double step) const {
    const TransferFunction& tf = transfer_function();
    {
        const std::lock_guard lock(tables_mutex_);
        for (const auto& t : tables_)
            if (t->step == step) return t;
    }
    // Made outside the lock (it is parallel); a frame racing for the same
    // step at worst makes it twice.
    auto made = std::make_shared<const Classification>(make_table(tf, step));
    const std::lock_guard lock(tables_mutex_);
    // The default step's table (first) stays; the oldest other one goes.
    if (tables_.size() > kTablesKept) tables_.erase(tables_.begin() + 1);
    tables_.push_back(made);
    return made;
}

CellBitsView SkipStructures::bits() const { return occupancy_ && blocks_ ? occupancy_->cell_bits() : CellBitsView{}; }

const Tree& SkipStructures::tree() const {
    const std::lock_guard lock(tree_mutex_);
    if (tree_pending_) {
        tree_ = occupancy_->tree_from_bits(*tf_, tree_params_);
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
