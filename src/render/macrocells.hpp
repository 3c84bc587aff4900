// SPDX-License-Identifier: Apache-2.0
#pragma once
// The skipping structure a user would pick instead of a k-d tree (Open VKL /
// OSPRay style): the cell grid cut into macrocells of 8^3 cells, each with a
// value range computed once per volume; per TF, one flag per macrocell: is
// the maximum opacity over that range positive? The rays walk it with a 3-D
// DDA.
//
// The range of macrocell [8i, 8i+8)^3 (in cells) covers the voxels
// [8i-1, 8i+9]^3, the corners of its cells and of the cells just around it:
// a DDA in floating point may attribute a sample that lies within rounding
// of a macrocell's boundary to that macrocell, and the sample's value then
// still lies in the range, so skipping stays exact.
#include <array>
#include <cstdint>
#include <vector>

#include "kdskip/transfer_function.hpp"
#include "kdskip/volume.hpp"

namespace kdskip::detail {

class Macrocells {
public:
    static constexpr std::int64_t kSize = 8;  // cells per macrocell edge

    // Value ranges of every macrocell (NaN voxels ignored) in each channel
    // (one volume, or a multi-channel volume's channels, of the same dims).
    Macrocells(const std::vector<Volume>& channels, int threads);
    // Recomputes the flags, visible where some channel's TF (tfs[c], null:
    // nothing) makes a value of its range visible; returns the number of
    // visible macrocells.
    std::int64_t set_transfer_functions(const std::vector<const TransferFunction*>& tfs, int threads);

    std::int64_t count() const { return std::int64_t(visible_.size()); }
    const std::array<std::int64_t, 3>& dims() const { return n_; }  // macrocells per axis
    bool visible(std::int64_t m) const { return visible_[std::size_t(m)] != 0; }
    std::int64_t index(const std::array<std::int64_t, 3>& m) const { return (m[2] * n_[1] + m[1]) * n_[0] + m[0]; }
    // The box of macrocell m in continuous voxel coordinates.
    std::array<std::array<double, 3>, 2> bounds(std::int64_t m) const;

private:
    std::array<std::int64_t, 3> cells_{};  // cell grid dims (voxel dims - 1)
    std::array<std::int64_t, 3> n_{};      // macrocells per axis
    std::vector<double> lo_, hi_;          // value range per channel and macrocell (channel-major)
    std::vector<std::uint8_t> visible_;
};

}  // namespace kdskip::detail
