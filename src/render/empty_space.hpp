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
#include <array>
#include <cstdint>
#include <vector>

#include "occupancy/cell_bits.hpp"

namespace kdskip::detail {

class BlockDistance {
public:
    static constexpr std::int32_t kBlock = 4;         // cells per block edge (one x nibble of a bit row)
    static constexpr std::uint8_t kMaxDistance = 8;  // cap: leaps over at most 15 blocks per axis

    void build(const CellBitsView& bits, int threads);

    const std::array<std::int32_t, 3>& dims() const { return n_; }  // blocks per axis
    // Distance of block (bx, by, bz) (inside the grid of blocks).
    std::uint8_t distance(std::int32_t bx, std::int32_t by, std::int32_t bz) const {
        return dist_[std::size_t((std::int64_t(bz) * n_[1] + by) * n_[0] + bx)];
    }
    // One byte per block, x fastest, then 3 bytes of padding (so that 32-bit
    // gathers at any block stay inside).
    const std::uint8_t* data() const { return dist_.data(); }

private:
    std::array<std::int32_t, 3> n_{0, 0, 0};
    std::vector<std::uint8_t> dist_, tmp_;
};

}  // namespace kdskip::detail
