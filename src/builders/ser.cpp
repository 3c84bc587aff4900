// SPDX-License-Identifier: Apache-2.0
// `ser`: Vidal et al.'s serial builder over one full summed-volume table.
#include "builders/ser.hpp"

#include "builders/split.hpp"
#include "occupancy/classify.hpp"
#include "occupancy/shrink.hpp"
#include "util/timer.hpp"

namespace kdskip::detail {

namespace {

// Classifies the whole grid serially into occ (1 byte per cell).
template <class T>
void classify_grid(const Volume& vol, Mode mode, const TransferFunction& tf, std::vector<std::uint8_t>& occ) {
    const Classifier<T> c(tf);
    const T* v = vol.as<T>();
    const auto& d = vol.dims();
    const auto g = grid_dims(d, mode);
    occ.resize(static_cast<std::size_t>(g[0] * g[1] * g[2]));
    if (occ.empty()) return;  // a grid with a zero extent (cell mode, a flat volume)
    // The next rows in y and z, which voxel mode does not read (and which
    // may lie past the volume there).
    const std::int64_t dy = mode == Mode::Voxel ? 0 : d[0], dz = mode == Mode::Voxel ? 0 : d[0] * d[1];
    for (std::int64_t z = 0; z < g[2]; ++z)
        for (std::int64_t y = 0; y < g[1]; ++y) {
            std::uint8_t* out = &occ[static_cast<std::size_t>((z * g[1] + y) * g[0])];
            const T* r00 = v + (z * d[1] + y) * d[0];
            classify_row(c, mode, r00, r00 + dy, r00 + dz, r00 + dz + dy, g[0], out);
        }
}

}  // namespace

void SerBuilder::do_prepare() {
    occupancy_ = {};
    svt32_.release();
    svt64_.release();
}

Tree SerBuilder::do_build(const TransferFunction& tf, const TreeParams& params) {
    Stopwatch watch;
    dispatch_scalar(volume_->type(), [&](auto t) { classify_grid<decltype(t)>(*volume_, mode_, tf, occupancy_); });
    times_.classify = watch.lap();

    const auto g = grid_dims(volume_->dims(), mode_);
    Tree tree;
    if (occupancy_.empty()) {  // nothing to index: the tree is empty
        tree.grid_dims = g;
        times_.index = watch.lap();
        return tree;
    }
    // 32-bit entries while every count fits, 64-bit beyond.
    const bool wide = g[0] * g[1] * g[2] >= (std::int64_t{1} << 32);
    auto run = [&](auto& svt) {
        svt.build(occupancy_.data(), g[0], g[1], g[2]);
        tree.occupied = svt.count(Box{{0, 0, 0}, {std::int32_t(g[0]), std::int32_t(g[1]), std::int32_t(g[2])}});
        times_.index = watch.lap();
        split_tree([&](const Box& r) { return shrink_to_tight(r, [&](const Box& b) { return svt.count(b); }); }, g,
                   params, tree);
        times_.split = watch.lap();
    };
    if (wide)
        run(svt64_);
    else
        run(svt32_);
    return tree;
}

std::size_t SerBuilder::aux_bytes() const {
    return occupancy_.capacity() + svt32_.bytes() + svt64_.bytes();
}

}  // namespace kdskip::detail
