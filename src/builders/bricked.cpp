// SPDX-License-Identifier: Apache-2.0
#include "builders/bricked.hpp"

#include <cstring>

#include "builders/split.hpp"
#include "occupancy/classify.hpp"
#include "occupancy/shrink.hpp"
#include "util/timer.hpp"

namespace kdskip::detail {

namespace {

// Count of occupied cells in local box [lo, hi) (coordinates 0..edge) of
// one brick's inclusive SVT s, x fastest, `e` cells per edge.
inline std::int32_t brick_count(const std::uint16_t* s, const std::array<std::int32_t, 3>& e, const Box& b) {
    auto at = [s, &e](std::int32_t x, std::int32_t y, std::int32_t z) -> std::int32_t {
        if (x == 0 || y == 0 || z == 0) return 0;
        return s[(std::int64_t(z - 1) * e[1] + (y - 1)) * e[0] + (x - 1)];
    };
    return at(b.hi[0], b.hi[1], b.hi[2]) - at(b.lo[0], b.hi[1], b.hi[2]) - at(b.hi[0], b.lo[1], b.hi[2]) -
           at(b.hi[0], b.hi[1], b.lo[2]) + at(b.lo[0], b.lo[1], b.hi[2]) + at(b.lo[0], b.hi[1], b.lo[2]) +
           at(b.hi[0], b.lo[1], b.lo[2]) - at(b.lo[0], b.lo[1], b.lo[2]);
}

// r intersected with brick c, in the brick's local coordinates.
inline Box to_local(const BrickLayout& layout, const Box& r, const std::array<std::int32_t, 3>& c) {
    Box l = box_intersection(r, layout.brick_box(c));
    for (int a = 0; a < 3; ++a) {
        l.lo[a] -= c[a] * layout.edge[a];
        l.hi[a] -= c[a] * layout.edge[a];
    }
    return l;
}

}  // namespace

void BrickedBuilder::do_prepare() {
    layout_ = BrickLayout(grid_dims(volume_->dims(), mode_), mode_);
    const std::size_t bytes =
        static_cast<std::size_t>(layout_.count() * layout_.voxels_per_brick()) * scalar_size(volume_->type());
    swizzled_.resize(bytes);
    dispatch_scalar(volume_->type(), [&](auto t) {
        using T = decltype(t);
        swizzle_bricks(volume_->as<T>(), volume_->dims(), layout_, threads_, reinterpret_cast<T*>(swizzled_.data()));
    });
    occupancy_.resize(static_cast<std::size_t>(layout_.count() * layout_.cells()));
    svt_.resize(occupancy_.size());
    brick_count_.resize(static_cast<std::size_t>(layout_.count()));
}

template <class T>
void BrickedBuilder::classify(const TransferFunction& tf) {
    const Classifier<T> c(tf);
    const T* all = reinterpret_cast<const T*>(swizzled_.data());
    const std::int64_t sx = layout_.span[0], sxy = sx * layout_.span[1];
    // The next rows in y and z, which voxel mode does not read (and which
    // may lie past the swizzled copy there).
    const std::int64_t dy = mode_ == Mode::Voxel ? 0 : sx, dz = mode_ == Mode::Voxel ? 0 : sxy;
    const auto& edge = layout_.edge;
    const std::int64_t cells = layout_.cells();
    par::parallel_for(0, layout_.count(), threads_, [&](std::int64_t b) {
        const auto e = layout_.extent(layout_.coords(b));
        std::uint8_t* out = occupancy_.data() + b * cells;
        if (e != edge) std::memset(out, 0, static_cast<std::size_t>(cells));
        const T* v = all + b * layout_.voxels_per_brick();
        for (std::int32_t z = 0; z < e[2]; ++z)
            for (std::int32_t y = 0; y < e[1]; ++y) {
                const T* r00 = v + z * sxy + y * sx;
                std::uint8_t* o = out + (std::int64_t(z) * edge[1] + y) * edge[0];
                classify_row(c, mode_, r00, r00 + dy, r00 + dz, r00 + dz + dy, e[0], o);
            }
    });
}

// Inclusive 3-D prefix sums per brick, in parallel over bricks.
void BrickedBuilder::build_tables() {
    const auto& e = layout_.edge;
    const std::int64_t cells = layout_.cells(), plane = std::int64_t(e[0]) * e[1];
    par::parallel_for(0, layout_.count(), threads_, [&](std::int64_t b) {
        const std::uint8_t* o = occupancy_.data() + b * cells;
        std::uint16_t* s = svt_.data() + b * cells;
        for (std::int32_t z = 0; z < e[2]; ++z)
            for (std::int32_t y = 0; y < e[1]; ++y) {
                const std::int64_t row = (std::int64_t(z) * e[1] + y) * e[0];
                std::uint16_t run = 0;
                for (std::int32_t x = 0; x < e[0]; ++x) {
                    run = std::uint16_t(run + o[row + x]);
                    std::uint16_t v = run;
                    if (y > 0) v = std::uint16_t(v + s[row - e[0] + x]);
                    if (z > 0) v = std::uint16_t(v + s[row - plane + x]);
                    if (y > 0 && z > 0) v = std::uint16_t(v - s[row - plane - e[0] + x]);
                    s[row + x] = v;
                }
            }
        brick_count_[static_cast<std::size_t>(b)] = s[cells - 1];
    });
}

std::int64_t BrickedBuilder::count(const Box& r) const {
    std::int64_t n = 0;
    for_each_overlapped_brick(layout_, r, [&](std::int64_t b, const auto& c) {
        if (brick_count_[static_cast<std::size_t>(b)] == 0) return;
        n += brick_count(svt_.data() + b * layout_.cells(), layout_.edge, to_local(layout_, r, c));
    });
    return n;
}

Box BrickedBuilder::tight_serial(const Box& r) const {
    return shrink_to_tight(r, [&](const Box& b) { return count(b); });
}

// Bricks per parallel task: a brick's local tight box takes well under a
// microsecond, a parallel call microseconds (far more on a loaded machine),
// so queries over a few bricks run serially: thin volumes make hundreds of
// thousands of such queries (docs/reliability.md, thin volumes).
constexpr std::int64_t kBricksPerTask = 64;

Box BrickedBuilder::tight_parallel(const Box& r) const {
    // Gather the overlapped non-empty bricks (empty ones culled in O(1)),
    // then local tight boxes in parallel, united.
    thread_local std::vector<std::pair<std::int64_t, std::array<std::int32_t, 3>>> scratch;
    auto& work = scratch;  // a reference, so that worker threads see this thread's list
    work.clear();
    for_each_overlapped_brick(layout_, r, [&](std::int64_t b, const auto& c) {
        if (brick_count_[static_cast<std::size_t>(b)] != 0) work.emplace_back(b, c);
    });
    return par::parallel_reduce(
        0, static_cast<std::int64_t>(work.size()), threads_, kEmptyBox,
        [&](std::int64_t i) {
            const auto& [b, c] = work[static_cast<std::size_t>(i)];
            const std::uint16_t* s = svt_.data() + b * layout_.cells();
            const auto& e = layout_.edge;
            Box local = shrink_to_tight(to_local(layout_, r, c), [s, &e](const Box& q) { return brick_count(s, e, q); });
            if (local.empty()) return kEmptyBox;
            for (int a = 0; a < 3; ++a) {
                local.lo[a] += c[a] * layout_.edge[a];
                local.hi[a] += c[a] * layout_.edge[a];
            }
            return local;
        },
        [](const Box& a, const Box& b) { return box_union(a, b); }, kBricksPerTask);
}

Tree BrickedBuilder::do_build(const TransferFunction& tf, const TreeParams& params) {
    Stopwatch watch;
    dispatch_scalar(volume_->type(), [&](auto t) { classify<decltype(t)>(tf); });
    times_.classify = watch.lap();
    build_tables();
    times_.index = watch.lap();
    Tree tree;
    for (auto n : brick_count_) tree.occupied += n;
    const auto& g = layout_.grid;
    if (parallel_queries_)
        split_tree([&](const Box& r) { return tight_parallel(r); }, g, params, tree);
    else
        split_tree([&](const Box& r) { return tight_serial(r); }, g, params, tree);
    times_.split = watch.lap();
    return tree;
}

std::size_t BrickedBuilder::aux_bytes() const {
    return swizzled_.capacity() + occupancy_.capacity() + svt_.capacity() * sizeof(std::uint16_t) +
           brick_count_.capacity() * sizeof(std::uint16_t);
}

}  // namespace kdskip::detail
