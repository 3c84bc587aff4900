// SPDX-License-Identifier: Apache-2.0
#pragma once
// The brute-force reference: the spec (docs/kdtree-spec.md) written down as
// directly as possible, with no tables and no cleverness, so that it is
// obviously correct. Every builder is tested against it. Only for small
// volumes (tight boxes cost O(V(region)) each).
#include <cstdint>
#include <vector>

#include "kdskip/transfer_function.hpp"
#include "kdskip/tree.hpp"
#include "kdskip/volume.hpp"

namespace kdskip::reference {

// Occupancy grid (1 = occupied), x fastest, from alpha() evaluated directly:
// voxel mode alpha(v) > 0; cell mode alpha > 0 at some s in [min, max] of
// the cell's 8 voxels, found by sampling alpha at the ends, at every control
// point inside and at the middle of every linear piece inside; label mode
// alpha > 0 at one of the cell's 8 voxels.
std::vector<std::uint8_t> occupancy(const Volume& volume, const TransferFunction& tf, Mode mode);

// The tree of the spec, by brute force over an occupancy grid.
Tree build(const std::vector<std::uint8_t>& occupancy, const std::array<std::int64_t, 3>& grid_dims,
           const TreeParams& params);
Tree build(const Volume& volume, const TransferFunction& tf, Mode mode, const TreeParams& params);

}  // namespace kdskip::reference
