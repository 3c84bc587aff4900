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

// out[i] = min over |s| <= kMaxDistance of max(|s|, in[i + s * stride]) for
// each of `count` lines of `len` entries, lines `line_stride` apart in
// groups: the 1-D step of the separable Chebyshev distance. Entries beyond
// the grid count as empty. The inner loop runs over contiguous x, so it
// vectorises.
void chebyshev_pass(const std::uint8_t* in, std::uint8_t* out, std::int64_t nx, std::int64_t len,
                    std::int64_t stride, std::int64_t groups, std::int64_t group_stride, int threads) {
    constexpr int kMax = BlockDistance::kMaxDistance;
    par::parallel_for(0, groups * len, threads, [&](std::int64_t job) {
        const std::int64_t g = job / len, i = job % len;
        std::uint8_t* o = out + g * group_stride + i * stride;
        const std::uint8_t* base = in + g * group_stride;
        std::fill(o, o + nx, std::uint8_t(kMax));
        for (int s = -kMax; s <= kMax; ++s) {
            const std::int64_t j = i + s;
            if (j < 0 || j >= len) continue;
            const std::uint8_t dist = std::uint8_t(s < 0 ? -s : s);
            min_max_row(o, base + j * stride, dist, nx);
        }
    });
}

}  // namespace

void BlockDistance::build(const CellBitsView& bits, int threads) {
    for (int a = 0; a < 3; ++a) n_[a] = std::int32_t((bits.grid[a] + kBlock - 1) / kBlock);
    const std::int64_t nx = n_[0], ny = n_[1], nz = n_[2], total = nx * ny * nz;
    dist_.assign(std::size_t(total + 3), 0);
    tmp_.resize(std::size_t(total + 3));
    if (total == 0) return;
    // Occupancy per 4^3 block: a 32x4x4 bit block holds 8 of them side by
    // side in x, one nibble of each of its 16 rows each. Then the x pass:
    // distance to the nearest occupied block along the row.
    constexpr std::int64_t kPerBitBlock = CellBitsView::kBlockX / kBlock;
    static_assert(CellBitsView::kBlockY == kBlock && CellBitsView::kBlockZ == kBlock);
    par::parallel_for(0, ny * nz, threads, [&](std::int64_t row) {
        const std::int64_t by = row % ny, bz = row / ny;
        std::uint8_t* o = tmp_.data() + row * nx;
        for (std::int64_t b = 0; b < bits.blocks[0]; ++b) {
            std::uint32_t any = 0;
            if (bits.rows && bits.block_nonzero(b, by, bz)) {
                const std::uint32_t* line = bits.rows + ((bz * bits.blocks[1] + by) * bits.blocks[0] + b) * 16;
                for (int w = 0; w < 16; ++w) any |= line[w];
            }
            for (std::int64_t j = 0; j < kPerBitBlock && b * kPerBitBlock + j < nx; ++j)
                o[b * kPerBitBlock + j] = ((any >> (kBlock * j)) & 0xFu) ? 0 : kMaxDistance;
        }
        for (std::int64_t x = 1; x < nx; ++x) o[x] = std::min<std::uint8_t>(o[x], std::uint8_t(std::min(o[x - 1] + 1, int(kMaxDistance))));
        for (std::int64_t x = nx - 2; x >= 0; --x) o[x] = std::min<std::uint8_t>(o[x], std::uint8_t(std::min(o[x + 1] + 1, int(kMaxDistance))));
    });
    // y pass (rows of x, within each z slice), then z pass (whole slices).
    chebyshev_pass(tmp_.data(), dist_.data(), nx, ny, nx, nz, nx * ny, threads);
    chebyshev_pass(dist_.data(), tmp_.data(), nx * ny, nz, nx * ny, 1, 0, threads);
    std::swap(dist_, tmp_);
    dist_.resize(std::size_t(total + 3));
    std::fill(dist_.begin() + total, dist_.end(), std::uint8_t(kMaxDistance));
}

}  // namespace kdskip::detail
