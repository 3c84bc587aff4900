// SPDX-License-Identifier: Apache-2.0
#pragma once
// Builders: objects that turn (volume, transfer function, mode, parameters)
// into the k-d tree of the spec (docs/kdtree-spec.md). All builders return
// the same tree, node for node; they differ in how fast they get there and
// what memory they hold.
//
//   auto builder = kdskip::make_builder(kdskip::kDefaultBuilder, threads);  // "fast"
//   builder->prepare(volume, kdskip::Mode::Voxel);   // once per volume
//   kdskip::Tree tree = builder->build(tf, params);  // after every TF edit
//   builder->last_times();                           // phase times of that build
//
// The volume must outlive the builder's use of it (builders may keep a view).
#include <cstddef>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "kdskip/diagnostics.hpp"
#include "kdskip/threads.hpp"
#include "kdskip/transfer_function.hpp"
#include "kdskip/tree.hpp"
#include "kdskip/volume.hpp"

namespace kdskip {

namespace detail {
class CellOccupancy;  // src/occupancy/cell_occupancy.hpp
}

// Wall-clock milliseconds of each phase (spec section 4).
struct PhaseTimes {
    double prepare = 0;   // once per volume, not part of total
    double classify = 0;  // TF -> occupancy
    double index = 0;     // tables that answer occupancy queries
    double split = 0;     // the recursion
    double total = 0;     // the whole rebuild
};

class Builder {
public:
    virtual ~Builder() = default;
    virtual std::string_view name() const = 0;

    // Once per volume (and mode): everything that does not depend on the TF.
    void prepare(const Volume& volume, Mode mode);
    // Rebuild for a TF; requires prepare().
    Tree build(const TransferFunction& tf, const TreeParams& params = {});

    const PhaseTimes& last_times() const { return times_; }
    // Bytes of auxiliary memory the builder holds now (beyond the volume).
    virtual std::size_t aux_bytes() const = 0;
    // For benchmarks: the blocks the last build classified voxel by voxel,
    // if the builder works that way (fast); nullopt otherwise.
    virtual std::optional<ClassifiedBlocks> classified_blocks() const { return std::nullopt; }
    // The per-cell occupancy bits the renderers read (the fast builder's), or
    // null for a builder that keeps none.
    virtual detail::CellOccupancy* cell_occupancy() { return nullptr; }
    int threads() const { return threads_; }
    Mode mode() const { return mode_; }

protected:
    explicit Builder(int threads);
    virtual void do_prepare() = 0;
    // Must fill times_.classify / index / split; total is measured around it.
    virtual Tree do_build(const TransferFunction& tf, const TreeParams& params) = 0;

    const Volume* volume_ = nullptr;
    Mode mode_ = Mode::Voxel;
    int threads_ = 1;
    PhaseTimes times_;
};

// Names accepted by make_builder, in the order reports list them.
const std::vector<std::string>& builder_names();
inline constexpr std::string_view kDefaultBuilder = "fast";
// The mode of `kdskip build`, `bench` and kdskip.build unless one is asked
// for: the paper's (the renderer always uses Mode::Cell).
inline constexpr Mode kDefaultMode = Mode::Voxel;
// Throws kdskip::Error for an unknown name or a thread count check_threads
// rejects (kdskip/threads.hpp: 1 to kMaxThreads; default_threads() there).
std::unique_ptr<Builder> make_builder(std::string_view name, int threads);

}  // namespace kdskip
