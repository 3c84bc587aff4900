// SPDX-License-Identifier: Apache-2.0
// The brute-force reference. Deliberately naive: alpha() evaluated directly,
// tight boxes by scanning every cell of the region.
#include "kdskip/reference.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>

#include "builders/split.hpp"
#include "kdskip/builder.hpp"

namespace kdskip::reference {

namespace {

// alpha > 0 somewhere in [lo, hi]: alpha is linear between breakpoints, so a
// positive value anywhere shows at an end, at a breakpoint, or at the middle
// of a linear piece.
bool positive_somewhere(const TransferFunction& tf, const std::vector<double>& breakpoints, double lo, double hi) {
    thread_local std::vector<double> s;
    s.assign({lo, hi});
    for (double b : breakpoints)
        if (b >= lo && b <= hi) s.push_back(b);
    std::sort(s.begin(), s.end());
    for (std::size_t i = 0; i < s.size(); ++i) {
        if (tf.alpha(s[i]) > 0) return true;
        if (i + 1 < s.size() && tf.alpha(s[i] + (s[i + 1] - s[i]) / 2) > 0) return true;
    }
    return false;
}

}  // namespace

std::vector<std::uint8_t> occupancy(const Volume& vol, const TransferFunction& tf, Mode mode) {
    const auto g = grid_dims(vol.dims(), mode);
    std::vector<std::uint8_t> occ(static_cast<std::size_t>(g[0] * g[1] * g[2]), 0);
    const std::vector<double> breakpoints = tf.breakpoints();
    for (std::int64_t z = 0; z < g[2]; ++z)
        for (std::int64_t y = 0; y < g[1]; ++y)
            for (std::int64_t x = 0; x < g[0]; ++x) {
                bool on = false;
                if (mode == Mode::Voxel) {
                    on = tf.alpha(vol.value(x, y, z)) > 0;
                } else if (mode == Mode::Label) {  // a visible corner (NaN never is)
                    for (int c = 0; c < 8; ++c) {
                        const double v = vol.value(x + (c & 1), y + ((c >> 1) & 1), z + (c >> 2));
                        on = on || (!std::isnan(v) && tf.alpha(v) > 0);
                    }
                } else {
                    double lo = std::numeric_limits<double>::infinity(), hi = -lo;
                    for (int c = 0; c < 8; ++c) {
                        double v = vol.value(x + (c & 1), y + ((c >> 1) & 1), z + (c >> 2));
                        if (std::isnan(v)) continue;
                        lo = std::min(lo, v);
                        hi = std::max(hi, v);
                    }
                    on = lo <= hi && positive_somewhere(tf, breakpoints, lo, hi);
                }
                occ[static_cast<std::size_t>((z * g[1] + y) * g[0] + x)] = on;
            }
    return occ;
}

Tree build(const std::vector<std::uint8_t>& occ, const std::array<std::int64_t, 3>& g, const TreeParams& params) {
    check_params(params);
    // Tight box by looking at every row of the region: the first and last
    // occupied cell of each row (memchr / memrchr, so real volumes are
    // affordable), united.
    auto tight = [&](const Box& r) {
        Box t = kEmptyBox;
        if (r.empty()) return t;
        const std::size_t n = static_cast<std::size_t>(r.hi[0] - r.lo[0]);
        for (std::int32_t z = r.lo[2]; z < r.hi[2]; ++z)
            for (std::int32_t y = r.lo[1]; y < r.hi[1]; ++y) {
                const std::uint8_t* row = &occ[static_cast<std::size_t>((z * g[1] + y) * g[0] + r.lo[0])];
                const void* first = std::memchr(row, 1, n);
                if (!first) continue;
                const auto* last = static_cast<const std::uint8_t*>(memrchr(row, 1, n));
                const auto x0 = static_cast<std::int32_t>(static_cast<const std::uint8_t*>(first) - row) + r.lo[0];
                const auto x1 = static_cast<std::int32_t>(last - row) + r.lo[0] + 1;
                t = box_union(t, Box{{x0, y, z}, {x1, y + 1, z + 1}});
            }
        return t;
    };
    Tree tree;
    detail::split_tree(tight, g, params, tree);
    for (auto o : occ) tree.occupied += o;
    tree.built_with.params = params;  // the mode and the volume are not known here
    return tree;
}

Tree build(const Volume& volume, const TransferFunction& tf, Mode mode, const TreeParams& params) {
    Tree tree = build(occupancy(volume, tf, mode), grid_dims(volume.dims(), mode), params);
    tree.built_with = {mode, params, tf.visible_set_hash(), volume.dims(), volume.type()};
    return tree;
}

}  // namespace kdskip::reference
