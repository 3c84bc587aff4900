// SPDX-License-Identifier: Apache-2.0
#include "render/macrocells.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "util/parallel.hpp"

namespace kdskip::detail {

Macrocells::Macrocells(const std::vector<Volume>& channels, int threads) {
    const Dims& d = channels.front().dims();
    for (int a = 0; a < 3; ++a) {
        cells_[a] = d[a] - 1;
        n_[a] = (cells_[a] + kSize - 1) / kSize;
    }
    const std::int64_t total = n_[0] * n_[1] * n_[2];
    lo_.assign(std::size_t(total) * channels.size(), std::numeric_limits<double>::infinity());
    hi_.assign(std::size_t(total) * channels.size(), -std::numeric_limits<double>::infinity());
    visible_.assign(std::size_t(total), 0);
    for (std::size_t ch = 0; ch < channels.size(); ++ch)
        dispatch_scalar(channels[ch].type(), [&](auto tag) {
            using T = decltype(tag);
            const T* v = channels[ch].as<T>();
            par::parallel_for(0, total, threads, [&](std::int64_t m) {
                const std::int64_t mx = m % n_[0], my = (m / n_[0]) % n_[1], mz = m / (n_[0] * n_[1]);
                // Voxels [8m - 1, 8m + 9] per axis (see the header).
                auto first = [](std::int64_t mc) { return std::max<std::int64_t>(mc * kSize - 1, 0); };
                auto last = [](std::int64_t mc, std::int64_t n) { return std::min(mc * kSize + kSize + 1, n - 1); };
                const std::int64_t x0 = first(mx), x1 = last(mx, d[0]);
                const std::int64_t y0 = first(my), y1 = last(my, d[1]);
                const std::int64_t z0 = first(mz), z1 = last(mz, d[2]);
                const std::size_t at = ch * std::size_t(total) + std::size_t(m);
                double lo = lo_[at], hi = hi_[at];
                for (std::int64_t z = z0; z <= z1; ++z)
                    for (std::int64_t y = y0; y <= y1; ++y) {
                        const T* row = v + (z * d[1] + y) * d[0];
                        for (std::int64_t x = x0; x <= x1; ++x) {
                            const double s = double(row[x]);
                            if (std::isnan(s)) continue;
                            lo = std::min(lo, s);
                            hi = std::max(hi, s);
                        }
                    }
                lo_[at] = lo;
                hi_[at] = hi;
            });
        });
}

std::int64_t Macrocells::set_transfer_functions(const std::vector<const TransferFunction*>& tfs, int threads) {
    const std::size_t total = visible_.size();
    return par::parallel_reduce(
        0, count(), threads, std::int64_t{0},
        [&](std::int64_t m) {
            // An all-NaN macrocell has lo > hi: never visible.
            bool vis = false;
            for (std::size_t ch = 0; ch < tfs.size() && !vis; ++ch) {
                const std::size_t at = ch * total + std::size_t(m);
                vis = tfs[ch] && tfs[ch]->visible_in(lo_[at], hi_[at]);
            }
            visible_[std::size_t(m)] = vis;
            return std::int64_t(vis);
        },
        [](std::int64_t a, std::int64_t b) { return a + b; });
}

std::array<std::array<double, 3>, 2> Macrocells::bounds(std::int64_t m) const {
    const std::array<std::int64_t, 3> c{m % n_[0], (m / n_[0]) % n_[1], m / (n_[0] * n_[1])};
    std::array<std::array<double, 3>, 2> b;
    for (int a = 0; a < 3; ++a) {
        b[0][a] = double(c[a] * kSize);
        b[1][a] = double(std::min((c[a] + 1) * kSize, cells_[a]));
    }
    return b;
}

}  // namespace kdskip::detail
