// SPDX-License-Identifier: Apache-2.0
#pragma once
// The paper's brick decomposition: the grid cut into bricks of at most
// 32^3 cells, each with its own copy of the voxels it needs (a brick-swizzled
// volume, made once at prepare; in cell and label mode with a one-voxel
// overlap) so that a brick is classified from one contiguous block of memory.
//
// Bricks are 32^3 cells when every axis of the grid has at least 32 cells.
// A thin axis gets a thinner brick (the next power of two over its extent),
// and the cells saved go to the longest axes instead (doubling them while the
// brick holds at most 32^3 cells, so its 16-bit counts cannot overflow):
// a 1048576x1x1 grid is 32 bricks of 32768x1x1 cells, not 32768 bricks of
// 32^3 cells each 99.9% padding (4 GB of tables for a 1 MiB volume, and
// counts that sum over thousands of bricks per query).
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
    std::array<std::int32_t, 3> edge{kBrick, kBrick, kBrick};  // cells per brick edge, per axis (powers of two)
    std::array<std::int32_t, 3> bricks{0, 0, 0};              // per axis
    std::array<std::int32_t, 3> span{kBrick, kBrick, kBrick};  // voxels per brick edge (edge + 1 in cell and label mode)

    BrickLayout() = default;
    BrickLayout(const std::array<std::int64_t, 3>& g, Mode mode) : grid(g) {
        std::array<std::int64_t, 3> room{};  // the smallest power of two >= the grid's extent
        for (int a = 0; a < 3; ++a) {
            room[a] = 1;
            while (room[a] < g[a]) room[a] *= 2;
            edge[a] = static_cast<std::int32_t>(std::min<std::int64_t>(kBrick, room[a]));
        }
        // Grow the axis with the most bricks while the brick stays <= 32^3.
        for (;;) {
            int grow = -1;
            std::int64_t most = 1;
            for (int a = 0; a < 3; ++a) {
                const std::int64_t n = (g[a] + edge[a] - 1) / edge[a];
                if (edge[a] < room[a] && n > most) grow = a, most = n;
            }
            if (grow < 0 || cells() * 2 > kBrickCells) break;
            edge[grow] *= 2;
        }
        for (int a = 0; a < 3; ++a) {
            bricks[a] = static_cast<std::int32_t>((g[a] + edge[a] - 1) / edge[a]);
            span[a] = edge[a] + (mode == Mode::Voxel ? 0 : 1);
        }
    }
    std::int64_t count() const { return std::int64_t(bricks[0]) * bricks[1] * bricks[2]; }
    std::int64_t index(std::int32_t bx, std::int32_t by, std::int32_t bz) const {
        return (std::int64_t(bz) * bricks[1] + by) * bricks[0] + bx;
    }
    std::array<std::int32_t, 3> coords(std::int64_t b) const {
        return {static_cast<std::int32_t>(b % bricks[0]), static_cast<std::int32_t>((b / bricks[0]) % bricks[1]),
                static_cast<std::int32_t>(b / (std::int64_t(bricks[0]) * bricks[1]))};
    }
    // Valid cells of brick c along each axis (its edge except at the far border).
    std::array<std::int32_t, 3> extent(const std::array<std::int32_t, 3>& c) const {
        std::array<std::int32_t, 3> e;
        for (int a = 0; a < 3; ++a)
            e[a] = static_cast<std::int32_t>(std::min<std::int64_t>(edge[a], grid[a] - std::int64_t(c[a]) * edge[a]));
        return e;
    }
    // Cells of a brick (<= kBrickCells) and voxels of its swizzled copy.
    std::int64_t cells() const { return std::int64_t(edge[0]) * edge[1] * edge[2]; }
    std::int64_t voxels_per_brick() const { return std::int64_t(span[0]) * span[1] * span[2]; }
    // The cells brick c covers, in grid coordinates.
    Box brick_box(const std::array<std::int32_t, 3>& c) const {
        return Box{{c[0] * edge[0], c[1] * edge[1], c[2] * edge[2]},
                   {(c[0] + 1) * edge[0], (c[1] + 1) * edge[1], (c[2] + 1) * edge[2]}};
    }
};

// Brick-swizzled copy of a volume: brick after brick, each span^3 voxels,
// x fastest; voxels beyond the volume repeat its border (they are never
// classified, the copy just stays in bounds).
template <class T>
void swizzle_bricks(const T* v, const Dims& d, const BrickLayout& layout, int threads, T* out) {
    const std::int64_t per = layout.voxels_per_brick();
    const auto& s = layout.span;
    par::parallel_for(0, layout.count(), threads, [&](std::int64_t b) {
        const auto c = layout.coords(b);
        T* dst = out + b * per;
        for (std::int32_t k = 0; k < s[2]; ++k) {
            const std::int64_t z = std::min<std::int64_t>(std::int64_t(c[2]) * layout.edge[2] + k, d[2] - 1);
            for (std::int32_t j = 0; j < s[1]; ++j) {
                const std::int64_t y = std::min<std::int64_t>(std::int64_t(c[1]) * layout.edge[1] + j, d[1] - 1);
                const T* row = v + (z * d[1] + y) * d[0];
                for (std::int32_t i = 0; i < s[0]; ++i) {
                    const std::int64_t x = std::min<std::int64_t>(std::int64_t(c[0]) * layout.edge[0] + i, d[0] - 1);
                    *dst++ = row[x];
                }
            }
        }
    });
}

// Calls fn(brick index, brick coords) for every brick that box r overlaps.
template <class Fn>
void for_each_overlapped_brick(const BrickLayout& layout, const Box& r, Fn&& fn) {
    if (r.empty()) return;
    const auto& e = layout.edge;
    for (std::int32_t bz = r.lo[2] / e[2]; bz <= (r.hi[2] - 1) / e[2]; ++bz)
        for (std::int32_t by = r.lo[1] / e[1]; by <= (r.hi[1] - 1) / e[1]; ++by)
            for (std::int32_t bx = r.lo[0] / e[0]; bx <= (r.hi[0] - 1) / e[0]; ++bx)
                fn(layout.index(bx, by, bz), std::array<std::int32_t, 3>{bx, by, bz});
}

}  // namespace kdskip::detail
