// SPDX-License-Identifier: Apache-2.0
#pragma once
// The TF's visible set as closed bounds in the volume's own scalar type, so
// that classification needs only <= and >= on raw values (SIMD friendly):
// a voxel v is occupied iff A_i <= v <= B_i for some i, and a cell with value
// range [lo, hi] iff lo <= B_i and hi >= A_i for some i. (One test serves
// both modes: a voxel is the range [v, v].)
//
// For integer types A_i / B_i are the smallest / largest integer inside the
// interval, which may cross (A_i > B_i) for a visible sliver between two
// integers: no voxel sees it, a cell spanning it does. For floating types an
// open end becomes the next representable value inside, so the closed test
// is exact; NaN fails every comparison and is never visible.
#include <cmath>
#include <algorithm>
#include <cstdint>
#include <limits>
#include <optional>
#include <type_traits>
#include <vector>

#include "kdskip/transfer_function.hpp"

namespace kdskip::detail {

template <class T>
struct VisibleBounds {
    std::vector<T> lo, hi;  // A_i and B_i

    bool overlaps(T l, T h) const {
        for (std::size_t i = 0; i < lo.size(); ++i)
            if (l <= hi[i] && h >= lo[i]) return true;
        return false;
    }
    // [l, h] lies within one bound: every value in it is visible.
    bool contains(T l, T h) const {
        for (std::size_t i = 0; i < lo.size(); ++i)
            if (lo[i] <= l && h <= hi[i]) return true;
        return false;
    }
};

namespace bounds_detail {

// Smallest float/double >= x (closed) or > x (open); largest <= x or < x.
template <class T>
T first_inside(double x, bool closed) {
    T f = static_cast<T>(x);
    if (double(f) < x || (!closed && double(f) == x)) f = std::nextafter(f, std::numeric_limits<T>::infinity());
    return f;
}
template <class T>
T last_inside(double x, bool closed) {
    T f = static_cast<T>(x);
    if (double(f) > x || (!closed && double(f) == x)) f = std::nextafter(f, -std::numeric_limits<T>::infinity());
    return f;
}

}  // namespace bounds_detail

// The empty value range, the identity of min / max: [+inf, -inf] (or
// [max, lowest] for integers), which no bound overlaps.
template <class T>
constexpr T range_init_lo() {
    return std::numeric_limits<T>::has_infinity ? std::numeric_limits<T>::infinity() : std::numeric_limits<T>::max();
}
template <class T>
constexpr T range_init_hi() {
    return std::numeric_limits<T>::has_infinity ? -std::numeric_limits<T>::infinity() : std::numeric_limits<T>::lowest();
}

template <class T>
VisibleBounds<T> make_bounds(const TransferFunction& tf) {
    using namespace bounds_detail;
    VisibleBounds<T> b;
    for (const Interval& iv : tf.visible()) {
        if constexpr (std::is_integral_v<T>) {
            constexpr double tmin = double(std::numeric_limits<T>::min()), tmax = double(std::numeric_limits<T>::max());
            // Integer-valued ends, clipped to T (a bound below T's range is
            // as good as T's minimum for the tests above).
            double a = iv.lo < tmin ? tmin : (iv.lo_closed ? std::ceil(iv.lo) : std::floor(iv.lo) + 1);
            double z = iv.hi > tmax ? tmax : (iv.hi_closed ? std::floor(iv.hi) : std::ceil(iv.hi) - 1);
            if (a > tmax || z < tmin) continue;
            b.lo.push_back(static_cast<T>(std::max(a, tmin)));
            b.hi.push_back(static_cast<T>(std::min(z, tmax)));
        } else {
            b.lo.push_back(first_inside<T>(iv.lo, iv.lo_closed));
            b.hi.push_back(last_inside<T>(iv.hi, iv.hi_closed));
        }
    }
    return b;
}

// Where the classification under `now` may differ from that under `before`:
// bounds such that a value range [l, h] that overlaps none of them has the
// same answer to every test above (overlaps, contains, and those of every
// sub-range -- a cell's, a voxel's) under both. For bound i of both, the
// values between its two A_i and between its two B_i: a range holding
// neither pair's values lies on the same side of both of each pair. Nullopt
// if the two have different counts of bounds (anything may differ).
template <class T>
std::optional<VisibleBounds<T>> changed_bounds(const VisibleBounds<T>& before, const VisibleBounds<T>& now) {
    if (before.lo.size() != now.lo.size()) return std::nullopt;
    VisibleBounds<T> changed;
    const auto add = [&](T a, T b) {
        if (a == b) return;
        changed.lo.push_back(std::min(a, b));
        changed.hi.push_back(std::max(a, b));
    };
    for (std::size_t i = 0; i < now.lo.size(); ++i) {
        add(before.lo[i], now.lo[i]);
        add(before.hi[i], now.hi[i]);
    }
    return changed;
}

}  // namespace kdskip::detail
