// SPDX-License-Identifier: Apache-2.0
#pragma once
// Summed-volume tables. A table over an (nx, ny, nz) grid of 0/1 cells is
// stored with one zero plane in front on each axis, (nx+1)(ny+1)(nz+1)
// entries, so a box count is 8 lookups with no branches.
#include <cstdint>
#include <vector>

#include "kdskip/tree.hpp"

namespace kdskip::detail {

template <class Entry>
class SummedVolumeTable {
public:
    // occ: nx*ny*nz cells (nonzero = occupied), x fastest. Serial, as in
    // Vidal et al.: one pass with running sums along x, then y, then z.
    void build(const std::uint8_t* occ, std::int64_t nx, std::int64_t ny, std::int64_t nz) {
        sx_ = nx + 1;
        sxy_ = (nx + 1) * (ny + 1);
        table_.assign(static_cast<std::size_t>(sxy_ * (nz + 1)), 0);
        for (std::int64_t z = 0; z < nz; ++z)
            for (std::int64_t y = 0; y < ny; ++y) {
                Entry row = 0;
                const std::uint8_t* src = occ + (z * ny + y) * nx;
                Entry* dst = &table_[static_cast<std::size_t>((z + 1) * sxy_ + (y + 1) * sx_ + 1)];
                const Entry* below = dst - sx_;     // (y, z+1) row
                const Entry* behind = dst - sxy_;   // (y+1, z) row
                const Entry* diag = behind - sx_;   // (y, z) row
                for (std::int64_t x = 0; x < nx; ++x) {
                    row += src[x] != 0;
                    dst[x] = row + below[x] + behind[x] - diag[x];
                }
            }
    }

    std::int64_t count(const Box& b) const {
        auto at = [&](std::int64_t x, std::int64_t y, std::int64_t z) {
            return static_cast<std::int64_t>(table_[static_cast<std::size_t>(z * sxy_ + y * sx_ + x)]);
        };
        return at(b.hi[0], b.hi[1], b.hi[2]) - at(b.lo[0], b.hi[1], b.hi[2]) - at(b.hi[0], b.lo[1], b.hi[2]) -
               at(b.hi[0], b.hi[1], b.lo[2]) + at(b.lo[0], b.lo[1], b.hi[2]) + at(b.lo[0], b.hi[1], b.lo[2]) +
               at(b.hi[0], b.lo[1], b.lo[2]) - at(b.lo[0], b.lo[1], b.lo[2]);
    }

    std::size_t bytes() const { return table_.size() * sizeof(Entry); }
    void release() { table_ = {}; }

private:
    std::vector<Entry> table_;
    std::int64_t sx_ = 0, sxy_ = 0;
};

}  // namespace kdskip::detail
