// SPDX-License-Identifier: Apache-2.0
// Classification of 32 consecutive cells or voxels into one 32-bit mask, for
// the fast builder: one Highway kernel for every SIMD target. Include it from
// a translation unit that hwy/foreach_target.h compiles once per target
// (src/builders/fast_classify.cpp); it defines its functions in
// kdskip::HWY_NAMESPACE. The 32 values are compared in vectors of up to 32
// lanes (one AVX2 vector of bytes, two of 16-bit values, ..., 32 single
// lanes on the scalar baseline) against the TF's closed visible bounds.

// Per-target include guard (Highway's toggle idiom): this file is included
// once per target.
#if defined(KDSKIP_OCCUPANCY_ROW_KERNELS_INL_H_) == defined(HWY_TARGET_TOGGLE)
#ifdef KDSKIP_OCCUPANCY_ROW_KERNELS_INL_H_
#undef KDSKIP_OCCUPANCY_ROW_KERNELS_INL_H_
#else
#define KDSKIP_OCCUPANCY_ROW_KERNELS_INL_H_
#endif

#include <hwy/highway.h>

#include <cstdint>
#include <type_traits>

#include "occupancy/bounds.hpp"
#include "util/simd_ops-inl.h"

HWY_BEFORE_NAMESPACE();
namespace kdskip::HWY_NAMESPACE {

// The vectors of a row of 32 values.
template <class T>
using RowTag = hn::CappedTag<T, 32>;

// The usual case, one bound, held in registers: no loop over bounds, no
// reload in the inner loops. Made once per block column. Not for a crossing
// integer bound (lo > hi, a visible sliver between two integers: AnyBound
// serves that rare case).
template <class T>
class OneBound {
public:
    static bool suits(const detail::VisibleBounds<T>& b) { return b.lo.size() == 1 && !(b.lo[0] > b.hi[0]); }
    explicit OneBound(const detail::VisibleBounds<T>& b) : lo_(hn::Set(d_, b.lo[0])), hi_(hn::Set(d_, b.hi[0])) {
        if constexpr (std::is_integral_v<T>) {
            offset_ = hn::Set(du_, U(b.lo[0]));
            span_ = hn::Set(du_, U(U(b.hi[0]) - U(b.lo[0])));
        }
    }
    // Bit i: the range [l_i, h_i] overlaps the bound.
    template <class V>
    std::uint64_t overlap_bits(V l, V h) const {
        return mask_bits(d_, hn::And(less_equal(l, hi_), less_equal(lo_, h)));
    }
    // Bit i: voxel v_i is visible. For integers lo <= v <= hi is one
    // unsigned compare, v - lo <= hi - lo (wrapping), instead of two and an
    // and.
    template <class V>
    std::uint64_t voxel_bits(V v) const {
        if constexpr (std::is_integral_v<T>) {
            return mask_bits(du_, less_equal(hn::Sub(hn::BitCast(du_, v), offset_), span_));
        } else {
            return overlap_bits(v, v);
        }
    }

private:
    using U = std::make_unsigned_t<std::conditional_t<std::is_integral_v<T>, T, int>>;
    using DU = hn::Rebind<std::conditional_t<std::is_integral_v<T>, U, T>, RowTag<T>>;
    RowTag<T> d_;
    DU du_;
    hn::Vec<RowTag<T>> lo_, hi_;
    hn::Vec<DU> offset_{}, span_{};
};

// Any number of bounds (a TF with several visible intervals, or a crossing
// one: its voxel test lo <= v <= hi fails for every v), splatted per call.
template <class T>
class AnyBound {
public:
    explicit AnyBound(const detail::VisibleBounds<T>& b) : b_(b) {}
    template <class V>
    std::uint64_t overlap_bits(V l, V h) const {
        const RowTag<T> d;
        auto any = hn::FirstN(d, 0);
        for (std::size_t i = 0; i < b_.lo.size(); ++i)
            any = hn::Or(any, hn::And(less_equal(l, hn::Set(d, b_.hi[i])), less_equal(hn::Set(d, b_.lo[i]), h)));
        return mask_bits(d, any);
    }
    template <class V>
    std::uint64_t voxel_bits(V v) const {
        return overlap_bits(v, v);
    }

private:
    const detail::VisibleBounds<T>& b_;
};

// Bits of 32 voxels row[0..31] (n == 32) or the first n < 32 of them. With
// `readable`, all 32 values may be read even if n < 32 (the row's last block
// runs on into the next row); the bits past n are masked off either way.
template <class T, class Bound>
HWY_INLINE std::uint32_t classify_voxels32(const Bound& bound, const T* row, int n, bool readable) {
    const RowTag<T> d;
    T pad[32];
    if (n < 32 && !readable) {  // the volume's very end: pad to 32 values
        for (int i = 0; i < 32; ++i) pad[i] = row[i < n ? i : n - 1];
        row = pad;
    }
    std::uint64_t m = 0;
    for (std::size_t j = 0; j < 32; j += hn::MaxLanes(d)) m |= bound.voxel_bits(hn::LoadU(d, row + j)) << j;
    return n < 32 ? std::uint32_t(m) & ((1u << n) - 1) : std::uint32_t(m);
}

// The bits of 32 cells (n == 32) or the first n < 32 whose corners are the
// four rows r00 (y, z), r10 (y+1, z), r01 (y, z+1), r11 (y+1, z+1): cell i
// spans voxels i and i+1 of each. `readable`: 33 values of every row may be
// read even if n < 32. bits(rows, j) gives the bits of the cells j.. of one
// vector.
template <class T, class CellBits>
HWY_INLINE std::uint32_t cells32(const T* r00, const T* r10, const T* r01, const T* r11, int n, bool readable,
                                 const CellBits& bits) {
    const RowTag<T> d;
    const T* rows[4] = {r00, r10, r01, r11};
    T pad[4][33];
    if (n < 32 && !readable) {  // the volume's very end: pad the n + 1 voxels to 33
        for (int r = 0; r < 4; ++r) {
            for (int i = 0; i < 33; ++i) pad[r][i] = rows[r][i <= n ? i : n];
            rows[r] = pad[r];
        }
    }
    std::uint64_t m = 0;
    for (std::size_t j = 0; j < 32; j += hn::MaxLanes(d)) m |= bits(rows, j) << j;
    return n < 32 ? std::uint32_t(m) & ((1u << n) - 1) : std::uint32_t(m);
}

// Cell mode: a cell is occupied iff the range of its 8 voxels overlaps a bound.
template <class T, class Bound>
HWY_INLINE std::uint32_t classify_cells32(const Bound& bound, const T* r00, const T* r10, const T* r01,
                                          const T* r11, int n, bool readable) {
    return cells32(r00, r10, r01, r11, n, readable, [&](const T* const* rows, std::size_t j) {
        const RowTag<T> d;
        auto lo = hn::Set(d, detail::range_init_lo<T>()), hi = hn::Set(d, detail::range_init_hi<T>());
        for (int r = 0; r < 4; ++r)
            for (int o = 0; o < 2; ++o) {
                const auto v = hn::LoadU(d, rows[r] + j + o);
                lo = keep_min(v, lo);
                hi = keep_max(v, hi);
            }
        return bound.overlap_bits(lo, hi);
    });
}

// Label mode: a cell is occupied iff one of its 8 voxels is visible.
template <class T, class Bound>
HWY_INLINE std::uint32_t classify_labels32(const Bound& bound, const T* r00, const T* r10, const T* r01,
                                           const T* r11, int n, bool readable) {
    return cells32(r00, r10, r01, r11, n, readable, [&](const T* const* rows, std::size_t j) {
        const RowTag<T> d;
        std::uint64_t any = 0;
        for (int r = 0; r < 4; ++r)
            for (int o = 0; o < 2; ++o) any |= bound.voxel_bits(hn::LoadU(d, rows[r] + j + o));
        return any;
    });
}

// Label mode by table: visible[v - first] says whether label v is visible.
// One lookup per voxel, whatever the number of visible labels; reads only
// the n + 1 voxels of each row.
template <class T>
HWY_INLINE std::uint32_t classify_labels32_table(const std::uint8_t* visible, std::int64_t first, const T* r00,
                                                 const T* r10, const T* r01, const T* r11, int n) {
    std::uint64_t corners = 0;  // bit j: a voxel j of the four rows is visible
    for (int j = 0; j <= n; ++j) {
        const unsigned any = visible[std::int64_t(r00[j]) - first] | visible[std::int64_t(r10[j]) - first] |
                             visible[std::int64_t(r01[j]) - first] | visible[std::int64_t(r11[j]) - first];
        corners |= std::uint64_t(any) << j;
    }
    const std::uint64_t cells = corners | corners >> 1;  // cell i: voxel column i or i + 1
    return n < 32 ? std::uint32_t(cells) & ((1u << n) - 1) : std::uint32_t(cells);
}

}  // namespace kdskip::HWY_NAMESPACE
HWY_AFTER_NAMESPACE();

#endif  // per-target include guard
