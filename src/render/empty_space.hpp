// SPDX-License-Identifier: Apache-2.0
#pragma once
// The finer level of the `hybrid` skipping, inside the tree's leaves: the
// cell grid cut into blocks of 4^3 cells, and per block the Chebyshev
// distance (in blocks, capped at kMaxDistance) to the nearest block holding
// an occupied cell (Deakin and Knackstedt 2020). Distance 0: the block holds
// an occupied cell; distance r >= 1: every block within r - 1 of it (a cube
// of 2r - 1 blocks per side) is empty, so a ray may leap over that cube.
// Rebuilt after every TF change from the fast builder's per-cell bits, in
// a fraction of a millisecond on 256^3.
//
// A coarse level on top, for the long empty stretches between the volume's
// box and its visible parts: blocks of 4^3 of those blocks (16^3 cells), a
// coarse block occupied when one of its blocks is at distance 0, and the
// same Chebyshev distance over coarse blocks (capped at kMaxCoarseDistance):
// one leap there crosses up to 7 coarse blocks beyond its own. And the box of the
// occupied blocks, and per 16^3-cell block the box of its occupied blocks,
// which the renderer projects onto the image to bound its rays.
#include <array>
#include <climits>
#include <cstdint>
#include <vector>

#include "occupancy/cell_bits.hpp"
#include "render/footprint.hpp"

namespace kdskip::detail {

class BlockDistance {
public:
    static constexpr std::int32_t kBlock = 4;         // cells per block edge (one x nibble of a bit row)
    static constexpr std::uint8_t kMaxDistance = 8;  // cap: leaps over at most 15 blocks per axis
    static constexpr std::int32_t kCoarse = 4;             // blocks per coarse block edge
    static constexpr std::int32_t kCoarseCells = kBlock * kCoarse;
    static constexpr std::uint8_t kMaxCoarseDistance = 8;  // cubes of up to 15 coarse blocks (240 cells) a side

    void build(const CellBitsView& bits, int threads);

    const std::array<std::int32_t, 3>& dims() const { return n_; }  // blocks per axis
    // Distance of block (bx, by, bz) (inside the grid of blocks).
    std::uint8_t distance(std::int32_t bx, std::int32_t by, std::int32_t bz) const {
        return dist_[std::size_t((std::int64_t(bz) * n_[1] + by) * n_[0] + bx)];
    }
    // One byte per block, x fastest (what the GL renderer uploads).
    const std::uint8_t* data() const { return dist_.data(); }

    const std::array<std::int32_t, 3>& coarse_dims() const { return nc_; }
    // Distance of coarse block (cx, cy, cz), in coarse blocks.
    std::uint8_t coarse_distance(std::int32_t cx, std::int32_t cy, std::int32_t cz) const {
        return coarse_[std::size_t((std::int64_t(cz) * nc_[1] + cy) * nc_[0] + cx)];
    }
    // The cells [lo, hi) of the blocks at distance 0, clipped to the cell
    // grid (empty when no cell is occupied): no occupied cell lies outside.
    const std::array<std::int32_t, 3>& occupied_lo() const { return box_lo_; }
    const std::array<std::int32_t, 3>& occupied_hi() const { return box_hi_; }
    // Per block of kFootprintCells^3 cells that holds a 4^3 block at
    // distance 0, the box of those 4^3 blocks, in cells (clipped to the
    // grid), in x-fastest order of the footprint blocks: what the
    // screen-space ray bounds project (footprint.hpp). No occupied cell lies
    // outside them.
    static constexpr std::int32_t kFootprintCells = 16;
    const std::vector<CellBox>& footprint_boxes() const { return footprint_; }

private:
    void build_coarse(const std::array<std::int64_t, 3>& cells);

    std::array<std::int32_t, 3> n_{0, 0, 0}, nc_{0, 0, 0};
    std::array<std::int32_t, 3> box_lo_{0, 0, 0}, box_hi_{0, 0, 0};
    struct MidBox {  // blocks at distance 0 in a footprint block: their box, in blocks
        std::int32_t lo[3] = {INT32_MAX, INT32_MAX, INT32_MAX}, hi[3] = {-1, -1, -1};
        void add(const std::array<std::int32_t, 3>& b) {
            for (int a = 0; a < 3; ++a) {
                lo[a] = b[std::size_t(a)] < lo[a] ? b[std::size_t(a)] : lo[a];
                hi[a] = b[std::size_t(a)] > hi[a] ? b[std::size_t(a)] : hi[a];
            }
        }
    };
    std::vector<std::uint8_t> dist_, tmp_, coarse_, coarse_tmp_;
    std::vector<MidBox> mid_;
    std::vector<CellBox> footprint_;
};

}  // namespace kdskip::detail
