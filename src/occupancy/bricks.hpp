// SPDX-License-Identifier: Apache-2.0
#pragma once
// The paper's brick decomposition: the grid cut into 32^3-cell bricks, each
// with its own copy of the voxels it needs (a brick-swizzled volume, made
// once at prepare; in cell mode with a one-voxel overlap) so that a brick is
// classified from one contiguous block of memory.
#include <algorithm>
#include <array>
#include <cstdint>
#include <vector>

#include "kdskip/tree.hpp"
#include "kdskip/volume.hpp"
#include "util/parallel.hpp"

namespace kdskip::detail {

inline constexpr std::int32_t kBrick = 32;
inline constexpr std::int32_t kBrickCells = kBrick * kBrick * kBrick;

struct BrickLayout {
    std::array<std::int64_t, 3> grid{0, 0, 0};
    std::array<std::int32_t, 3> bricks{0, 0, 0};  // per axis
    std::int32_t span = kBrick;                   // voxels per brick edge (33 in cell mode)

    BrickLayout() = default;
    BrickLayout(const std::array<std::int64_t, 3>& g, Mode mode) : grid(g), span(mode == Mode::Cell ? kBrick + 1 : kBrick) {
        for (int a = 0; a < 3; ++a) bricks[a] = static_cast<std::int32_t>((g[a] + kBrick - 1) / kBrick);
    }
    std::int64_t count() const { return std::int64_t(bricks[0]) * bricks[1] * bricks[2]; }
    std::int64_t index(std::int32_t bx, std::int32_t by, std::int32_t bz) const {
        return (std::int64_t(bz) * bricks[1] + by) * bricks[0] + bx;
    }
    std::array<std::int32_t, 3> coords(std::int64_t b) const {
        return {static_cast<std::int32_t>(b % bricks[0]), static_cast<std::int32_t>((b / bricks[0]) % bricks[1]),
                static_cast<std::int32_t>(b / (std::int64_t(bricks[0]) * bricks[1]))};
    }
    // Valid cells of brick b along each axis (32 except at the far border).
    std::array<std::int32_t, 3> extent(const std::array<std::int32_t, 3>& c) const {
        std::array<std::int32_t, 3> e;
        for (int a = 0; a < 3; ++a) e[a] = static_cast<std::int32_t>(std::min<std::int64_t>(kBrick, grid[a] - std::int64_t(c[a]) * kBrick));
        return e;
    }
    std::int64_t voxels_per_brick() const { return std::int64_t(span) * span * span; }
};

// Brick-swizzled copy of a volume: brick after brick, each span^3 voxels,
// x fastest; voxels beyond the volume repeat its border (they are never
// classified, the copy just stays in bounds).
template <class T>
void swizzle_bricks(const T* v, const Dims& d, const BrickLayout& layout, int threads, T* out) {
    const std::int64_t per = layout.voxels_per_brick();
    const std::int32_t s = layout.span;
    par::parallel_for(0, layout.count(), threads, [&](std::int64_t b) {
        const auto c = layout.coords(b);
        T* dst = out + b * per;
        for (std::int32_t k = 0; k < s; ++k) {
            const std::int64_t z = std::min<std::int64_t>(std::int64_t(c[2]) * kBrick + k, d[2] - 1);
            for (std::int32_t j = 0; j < s; ++j) {
                const std::int64_t y = std::min<std::int64_t>(std::int64_t(c[1]) * kBrick + j, d[1] - 1);
                const T* row = v + (z * d[1] + y) * d[0];
                for (std::int32_t i = 0; i < s; ++i) {
                    const std::int64_t x = std::min<std::int64_t>(std::int64_t(c[0]) * kBrick + i, d[0] - 1);
                    *dst++ = row[x];
                }
            }
        }
    });
}

// Boxes that cover brick (bx, by, bz) in grid coordinates.
inline Box brick_box(const std::array<std::int32_t, 3>& c) {
    return Box{{c[0] * kBrick, c[1] * kBrick, c[2] * kBrick}, {(c[0] + 1) * kBrick, (c[1] + 1) * kBrick, (c[2] + 1) * kBrick}};
}

// Calls fn(brick index, brick coords) for every brick that box r overlaps.
template <class Fn>
void for_each_overlapped_brick(const BrickLayout& layout, const Box& r, Fn&& fn) {
    if (r.empty()) return;
    for (std::int32_t bz = r.lo[2] / kBrick; bz <= (r.hi[2] - 1) / kBrick; ++bz)
        for (std::int32_t by = r.lo[1] / kBrick; by <= (r.hi[1] - 1) / kBrick; ++by)
            for (std::int32_t bx = r.lo[0] / kBrick; bx <= (r.hi[0] - 1) / kBrick; ++bx)
                fn(layout.index(bx, by, bz), std::array<std::int32_t, 3>{bx, by, bz});
}

}  // namespace kdskip::detail
