// SPDX-License-Identifier: Apache-2.0
#include "render/empty_space.hpp"

#include <algorithm>

#include "util/parallel.hpp"

namespace kdskip::detail {

namespace {

// o[x] = min(o[x], max(dist, src[x])): one offset of the window, vectorised.
void min_max_row(std::uint8_t* __restrict o, const std::uint8_t* __restrict src, std::uint8_t dist, std::int64_t n) {
    for (std::int64_t x = 0; x < n; ++x) {
        const std::uint8_t m = src[x] > dist ? src[x] : dist;
        o[x] = o[x] < m ? o[x] : m;
    }
}

// The 1-D step of the separable Chebyshev distance, out[i] = min over
// |s| <= kMax of max(|s|, in[i + s]), entries beyond the line
// counting as empty: one long vectorised min_max_row per offset s over
// `count` entries at once. Element i of the line starts at i * stride
// (count entries each, count <= stride); `len` elements per line. The y pass
// runs it on a slice (count = stride = nx), the z pass on a slab of x-y
// entries (stride = a slice).
void chebyshev_lines(const std::uint8_t* in, std::uint8_t* out, std::int64_t count, std::int64_t stride,
                     std::int64_t len, int kMax = BlockDistance::kMaxDistance) {
    if (count == stride) {  // contiguous: one row per offset
        std::fill(out, out + count * len, std::uint8_t(kMax));
        for (int s = -kMax; s <= kMax; ++s) {
            const std::int64_t first = std::max<std::int64_t>(0, -s), last = std::min<std::int64_t>(len, len - s);
            if (first >= last) continue;
            min_max_row(out + first * count, in + (first + s) * count, std::uint8_t(s < 0 ? -s : s), (last - first) * count);
        }
        return;
    }
    for (std::int64_t i = 0; i < len; ++i) std::fill(out + i * stride, out + i * stride + count, std::uint8_t(kMax));
    for (int s = -kMax; s <= kMax; ++s)
        for (std::int64_t i = std::max<std::int64_t>(0, -s); i < std::min<std::int64_t>(len, len - s); ++i)
            min_max_row(out + i * stride, in + (i + s) * stride, std::uint8_t(s < 0 ? -s : s), count);
}

}  // namespace

void BlockDistance::build(const CellBitsView& bits, int threads) {
    for (int a = 0; a < 3; ++a) n_[a] = std::int32_t((bits.grid[a] + kBlock - 1) / kBlock);
    const std::int64_t nx = n_[0], ny = n_[1], nz = n_[2], total = nx * ny * nz;
    dist_.assign(std::size_t(total), 0);
    tmp_.resize(std::size_t(total));
    if (total == 0) {
        build_coarse(bits.grid);
        return;
    }
    // Per z slice: occupancy per 4^3 block (a 32x4x4 bit block holds 8 of
    // them side by side in x, one nibble of each of its 16 rows each) as 0 or
    // kMaxDistance, then the x pass on each row, padded with empty entries,
    // then the y pass over the slice.
    constexpr std::int64_t kPerBitBlock = CellBitsView::kBlockX / kBlock;
    constexpr int kMax = kMaxDistance;
    static_assert(CellBitsView::kBlockY == kBlock && CellBitsView::kBlockZ == kBlock);
    par::parallel_for(0, nz, threads, [&](std::int64_t bz) {
        std::vector<std::uint8_t> row(std::size_t(nx + 2 * kMax), std::uint8_t(kMax));
        std::uint8_t* occ = row.data() + kMax;
        std::uint8_t* slice = dist_.data() + bz * nx * ny;
        for (std::int64_t by = 0; by < ny; ++by) {
            for (std::int64_t b = 0; b < bits.blocks[0]; ++b) {
                std::uint32_t any = 0;
                if (bits.rows && bits.block_nonzero(b, by, bz)) {
                    const std::uint32_t* line = bits.line(b, by, bz);
                    for (int w = 0; w < 16; ++w) any |= line[w];
                }
                for (std::int64_t j = 0; j < kPerBitBlock && b * kPerBitBlock + j < nx; ++j)
                    occ[b * kPerBitBlock + j] = ((any >> (kBlock * j)) & 0xFu) ? 0 : kMax;
            }
            std::uint8_t* o = slice + by * nx;
            std::fill(o, o + nx, std::uint8_t(kMax));
            for (int s = -kMax; s <= kMax; ++s) min_max_row(o, occ + s, std::uint8_t(s < 0 ? -s : s), nx);
        }
        chebyshev_lines(slice, tmp_.data() + bz * nx * ny, nx, nx, ny);
    });
    // z pass, in slabs of x-y entries.
    const std::int64_t slice = nx * ny, slab = std::max<std::int64_t>(4096, (slice + threads - 1) / threads);
    par::parallel_for(0, (slice + slab - 1) / slab, threads, [&](std::int64_t part) {
        const std::int64_t begin = part * slab, size = std::min(slab, slice - begin);
        chebyshev_lines(tmp_.data() + begin, dist_.data() + begin, size, slice, nz);
    });
    std::fill(dist_.begin() + total, dist_.end(), std::uint8_t(kMaxDistance));
    build_coarse(bits.grid);
}

void BlockDistance::build_coarse(const std::array<std::int64_t, 3>& cells) {
    for (int a = 0; a < 3; ++a) nc_[a] = (n_[a] + kCoarse - 1) / kCoarse;
    const std::int64_t cx = nc_[0], cy = nc_[1], cz = nc_[2], total = std::int64_t(cx) * cy * cz;
    constexpr int kMax = kMaxCoarseDistance;
    coarse_.assign(std::size_t(total), std::uint8_t(kMax));
    coarse_tmp_.resize(std::size_t(total));
    std::array<std::int32_t, 3> lo{n_[0], n_[1], n_[2]}, hi{-1, -1, -1};
    // Per footprint block: the box of its blocks at distance 0 (in blocks;
    // lo > hi: none).
    constexpr std::int32_t kMid = kFootprintCells / kBlock;
    static_assert(kFootprintCells % kBlock == 0);
    const std::int64_t mx = (n_[0] + kMid - 1) / kMid, my = (n_[1] + kMid - 1) / kMid, mz = (n_[2] + kMid - 1) / kMid;
    mid_.assign(std::size_t(mx * my * mz), MidBox{});
    // Per row of blocks: its first and last block at distance 0 (most rows
    // have none), then the coarse blocks holding one.
    for (std::int32_t bz = 0; bz < n_[2]; ++bz)
        for (std::int32_t by = 0; by < n_[1]; ++by) {
            const std::uint8_t* row = dist_.data() + (std::int64_t(bz) * n_[1] + by) * n_[0];
            const std::uint8_t* end = row + n_[0];
            const std::uint8_t* first = std::find(row, end, std::uint8_t(0));
            if (first == end) continue;
            const std::uint8_t* back = end - 1;
            while (*back != 0) --back;  // stops at `first` at the latest
            const std::int32_t last = std::int32_t(back - row);
            lo = {std::min(lo[0], std::int32_t(first - row)), std::min(lo[1], by), std::min(lo[2], bz)};
            hi = {std::max(hi[0], last), std::max(hi[1], by), std::max(hi[2], bz)};
            std::uint8_t* coarse_row = coarse_.data() + ((bz / kCoarse) * cy + by / kCoarse) * cx;
            MidBox* mid_row = mid_.data() + ((bz / kMid) * my + by / kMid) * mx;
            for (std::int32_t bx = std::int32_t(first - row); bx <= last; ++bx)
                if (row[bx] == 0) {
                    coarse_row[bx / kCoarse] = 0;
                    mid_row[bx / kMid].add({bx, by, bz});
                }
        }
    footprint_.clear();
    for (std::int64_t z = 0; z < mz; ++z)
        for (std::int64_t y = 0; y < my; ++y)
            for (std::int64_t x = 0; x < mx; ++x) {
                const MidBox& m = mid_[std::size_t((z * my + y) * mx + x)];
                if (m.lo[0] > m.hi[0]) continue;
                CellBox b;
                for (int a = 0; a < 3; ++a) {
                    b.lo[a] = m.lo[a] * kBlock;
                    b.hi[a] = std::int32_t(std::min<std::int64_t>((m.hi[a] + 1) * kBlock, cells[std::size_t(a)]));
                }
                footprint_.push_back(b);
            }
    for (int a = 0; a < 3; ++a) {
        box_lo_[a] = hi[a] < 0 ? 0 : lo[a] * kBlock;
        box_hi_[a] = hi[a] < 0 ? 0 : std::int32_t(std::min<std::int64_t>((hi[a] + 1) * kBlock, cells[std::size_t(a)]));
    }
    if (total == 0) return;
    // Separable, as the fine level, but small enough to do serially.
    for (std::int64_t row = 0; row < cy * cz; ++row)
        chebyshev_lines(coarse_.data() + row * cx, coarse_tmp_.data() + row * cx, 1, 1, cx, kMax);
    for (std::int64_t z = 0; z < cz; ++z)
        chebyshev_lines(coarse_tmp_.data() + z * cx * cy, coarse_.data() + z * cx * cy, cx, cx, cy, kMax);
    chebyshev_lines(coarse_.data(), coarse_tmp_.data(), cx * cy, cx * cy, cz, kMax);
    coarse_.swap(coarse_tmp_);
}

}  // namespace kdskip::detail
