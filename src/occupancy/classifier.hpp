// SPDX-License-Identifier: Apache-2.0
#pragma once
// Classification: scalar value (voxel mode) or value range (cell mode) ->
// occupied or not, exactly as the TF's visible set says. 8- and 16-bit types
// get lookup tables rebuilt per TF; wider types ask the visible set.
#include <cmath>
#include <cstdint>
#include <limits>
#include <type_traits>
#include <vector>

#include "kdskip/transfer_function.hpp"
#include "occupancy/bounds.hpp"

namespace kdskip::detail {

template <class T>
inline constexpr bool kTabulated = std::is_integral_v<T> && sizeof(T) <= 2;

template <class T>
class Classifier {
public:
    explicit Classifier(const TransferFunction& tf) : tf_(tf) {
        if constexpr (kTabulated<T>) {
            constexpr std::int64_t lo = std::numeric_limits<T>::min(), hi = std::numeric_limits<T>::max();
            constexpr std::size_t n = static_cast<std::size_t>(hi - lo + 1);
            point_.assign(n, 0);
            seg_prefix_.assign(n + 1, 0);
            // Only values near visible intervals need a look: the rest stay 0.
            // (Segment [v, v+1] touches an interval starting at lo from
            // v = floor(lo) - 1 on.)
            for (const Interval& iv : tf.visible()) {
                double a = std::max<double>(std::floor(iv.lo) - 1, double(lo));
                double b = std::min<double>(std::ceil(iv.hi), double(hi));
                for (std::int64_t v = std::int64_t(a); v <= std::int64_t(b); ++v) {
                    std::size_t i = static_cast<std::size_t>(v - lo);
                    point_[i] = point_[i] | std::uint8_t(tf.visible_at(double(v)));
                    if (v < hi) seg_prefix_[i + 1] = seg_prefix_[i + 1] | std::uint32_t(tf.visible_in(double(v), double(v + 1)));
                }
            }
            for (std::size_t i = 0; i < n; ++i) seg_prefix_[i + 1] += seg_prefix_[i];
        }
    }

    // Is a voxel of value v occupied?
    bool voxel(T v) const {
        if constexpr (kTabulated<T>)
            return point_[index(v)] != 0;
        else
            return tf_.visible_at(double(v));
    }
    // Is alpha(s) > 0 for some s in [lo, hi]? (lo > hi, e.g. all-NaN cells: no.)
    bool range(T lo, T hi) const {
        if constexpr (kTabulated<T>) {
            if (lo > hi) return false;
            return point_[index(lo)] != 0 || seg_prefix_[index(hi)] != seg_prefix_[index(lo)];
        } else {
            return tf_.visible_in(double(lo), double(hi));
        }
    }
    // The voxel lookup table (8/16-bit types only), indexed by v - min(T).
    const std::uint8_t* table() const { return point_.data(); }

private:
    static std::size_t index(T v) {
        return static_cast<std::size_t>(std::int64_t(v) - std::int64_t(std::numeric_limits<T>::min()));
    }
    const TransferFunction& tf_;
    std::vector<std::uint8_t> point_;        // point_[v]: v visible
    std::vector<std::uint32_t> seg_prefix_;  // # of j < v with [j, j+1] visible
};

// Min and max that skip NaNs (NaN voxels are never visible). With only NaNs
// the result is lo > hi, which classifies as empty.
template <class T>
struct MinMax {
    T lo = range_init_lo<T>();
    T hi = range_init_hi<T>();
    void add(T v) {
        if constexpr (std::is_floating_point_v<T>) {
            if (std::isnan(v)) return;
        }
        lo = v < lo ? v : lo;
        hi = v > hi ? v : hi;
    }
    // Union of two ranges; an empty one (lo > hi) changes nothing.
    void merge(const MinMax& o) {
        lo = o.lo < lo ? o.lo : lo;
        hi = o.hi > hi ? o.hi : hi;
    }
};

}  // namespace kdskip::detail
