#pragma once
// Classification of 32 consecutive cells into one 32-bit mask, for the fast
// builder. With AVX2 (x86-64-v3) the 32 values are compared as
// 256-bit vectors (GCC vector extensions) against the closed visible bounds;
// otherwise a scalar loop does the same test.
#include <cstdint>
#include <cstring>
#include <limits>
#include <type_traits>
#include <vector>

#include "occupancy/bounds.hpp"

#if defined(__AVX2__)
#include <immintrin.h>
#define KDSKIP_SIMD_ROWS 1
#endif

namespace kdskip::detail {

// Value range of a cell or a voxel (lo == hi); NaN-free except that a range
// with nothing but NaNs is [+inf, -inf] (or [max, lowest]), which no bound
// overlaps.
template <class T>
inline std::uint32_t classify_ranges_scalar(const VisibleBounds<T>& b, const T* lo, const T* hi, int n) {
    std::uint32_t m = 0;
    for (int i = 0; i < n; ++i) m |= std::uint32_t(b.overlaps(lo[i], hi[i])) << i;
    return m;
}

template <class T>
constexpr T range_init_lo() {
    return std::numeric_limits<T>::has_infinity ? std::numeric_limits<T>::infinity() : std::numeric_limits<T>::max();
}
template <class T>
constexpr T range_init_hi() {
    return std::numeric_limits<T>::has_infinity ? -std::numeric_limits<T>::infinity() : std::numeric_limits<T>::lowest();
}

#ifdef KDSKIP_SIMD_ROWS

template <class T>
struct Vec {
    typedef T type __attribute__((vector_size(32)));
    static constexpr int lanes = 32 / sizeof(T);
    static type load(const T* p) {
        type v;
        std::memcpy(&v, p, sizeof v);
        return v;
    }
    static type splat(T x) {
        type v;
        for (int i = 0; i < lanes; ++i) v[i] = x;
        return v;
    }
    // One bit per lane of a comparison mask (all-ones / zero lanes).
    template <class M>
    static std::uint32_t bits(M mask) {
        // No PEXT: it is microcoded and slow on AMD before Zen 3.
        const auto m = reinterpret_cast<__m256i>(mask);
        if constexpr (sizeof(T) == 1) return static_cast<std::uint32_t>(_mm256_movemask_epi8(m));
        if constexpr (sizeof(T) == 2) {  // 16 lanes of 0 / -1: pack to bytes, keep the order
            const __m128i b = _mm_packs_epi16(_mm256_castsi256_si128(m), _mm256_extracti128_si256(m, 1));
            return static_cast<std::uint32_t>(_mm_movemask_epi8(b));
        }
        if constexpr (sizeof(T) == 4) return static_cast<std::uint32_t>(_mm256_movemask_ps(_mm256_castsi256_ps(m)));
        return static_cast<std::uint32_t>(_mm256_movemask_pd(_mm256_castsi256_pd(m)));
    }
};

// The bounds as splatted vectors, made once per TF.
template <class T>
struct SimdBounds {
    using V = typename Vec<T>::type;
    std::vector<V> lo, hi;
    explicit SimdBounds(const VisibleBounds<T>& b) {
        for (std::size_t i = 0; i < b.lo.size(); ++i) {
            lo.push_back(Vec<T>::splat(b.lo[i]));
            hi.push_back(Vec<T>::splat(b.hi[i]));
        }
    }
    // Mask of the lanes whose range [l, h] overlaps a bound.
    std::uint32_t voxel_bits(V v) const { return overlap_bits(v, v); }
    std::uint32_t overlap_bits(V l, V h) const {
        if (lo.size() == 1) return Vec<T>::bits((l <= hi[0]) & (h >= lo[0]));  // the usual case
        decltype(l < h) any = {};
        for (std::size_t i = 0; i < lo.size(); ++i) any |= (l <= hi[i]) & (h >= lo[i]);
        return Vec<T>::bits(any);
    }
};

// The usual case, one bound, held in registers: no loop, no size test, no
// reload through the vectors of SimdBounds in the inner loops.
template <class T>
struct OneSimdBound {
    using V = typename Vec<T>::type;
    V lo, hi;
    explicit OneSimdBound(const SimdBounds<T>& sb) : lo(sb.lo[0]), hi(sb.hi[0]) {
        if constexpr (std::is_integral_v<T>) {
            crossing = sb.lo[0][0] > sb.hi[0][0];
            offset = reinterpret_cast<UV>(lo);
            span = reinterpret_cast<UV>(hi) - offset;
        }
    }
    std::uint32_t overlap_bits(V l, V h) const { return Vec<T>::bits((l <= hi) & (h >= lo)); }
    // Voxels: for integers lo <= v <= hi is one unsigned compare,
    // v - lo <= hi - lo (wrapping), instead of two and an and. A crossing
    // bound (a sliver between two integers) holds no voxel.
    std::uint32_t voxel_bits(V v) const {
        if constexpr (std::is_integral_v<T>) {
            if (crossing) return 0;
            return Vec<T>::bits(reinterpret_cast<UV>(v) - offset <= span);
        } else {
            return overlap_bits(v, v);
        }
    }

private:
    using U = std::make_unsigned_t<std::conditional_t<std::is_integral_v<T>, T, int>>;
    typedef U UV __attribute__((vector_size(32)));
    UV offset{}, span{};
    bool crossing = false;
};

#else

// Without SIMD the scalar bounds serve as they are.
template <class T>
struct SimdBounds {
    explicit SimdBounds(const VisibleBounds<T>&) {}
};
template <class T>
struct OneSimdBound {
    explicit OneSimdBound(const SimdBounds<T>&) {}
};

#endif

// Bits of 32 voxels row[0..31] (n == 32) or the first n < 32 of them. With
// `readable`, all 32 values may be read even if n < 32 (the row's last block
// runs on into the next row); the bits past n are masked off either way.
template <class T, class SB>
inline std::uint32_t classify_voxels32(const VisibleBounds<T>& b, const SB& sb, const T* row, int n,
                                       bool readable = false) {
#ifdef KDSKIP_SIMD_ROWS
    using V = Vec<T>;
    T pad[32];
    if (n < 32 && !readable) {  // the volume's very end: pad to 32 values
        for (int i = 0; i < 32; ++i) pad[i] = row[i < n ? i : n - 1];
        row = pad;
    }
    std::uint32_t m = 0;
    for (int j = 0; j < 32; j += V::lanes) {
        const auto v = V::load(row + j);
        m |= sb.voxel_bits(v) << j;
    }
    (void)b;
    return n < 32 ? m & ((1u << n) - 1) : m;
#else
    (void)sb;
    (void)readable;
    return classify_ranges_scalar(b, row, row, n);
#endif
}

// Bits of 32 cells (n == 32) or the first n < 32: cell i spans voxels i and
// i+1 of the four rows r00 (y, z), r10 (y+1, z), r01 (y, z+1), r11 (y+1, z+1).
// `readable`: 33 values of every row may be read even if n < 32.
template <class T, class SB>
inline std::uint32_t classify_cells32(const VisibleBounds<T>& b, const SB& sb, const T* r00,
                                      const T* r10, const T* r01, const T* r11, int n, bool readable = false) {
    const T* rows[4] = {r00, r10, r01, r11};
#ifdef KDSKIP_SIMD_ROWS
    using V = Vec<T>;
    T pad[4][33];
    if (n < 32 && !readable) {  // the volume's very end: pad the n + 1 voxels to 33
        for (int r = 0; r < 4; ++r) {
            for (int i = 0; i < 33; ++i) pad[r][i] = rows[r][i <= n ? i : n];
            rows[r] = pad[r];
        }
    }
    std::uint32_t m = 0;
    for (int j = 0; j < 32; j += V::lanes) {
        auto lo = V::splat(range_init_lo<T>()), hi = V::splat(range_init_hi<T>());
        for (const T* r : rows)
            for (int o = 0; o < 2; ++o) {
                const auto v = V::load(r + j + o);
                // Written so that a NaN v leaves lo and hi unchanged.
                lo = v < lo ? v : lo;
                hi = v > hi ? v : hi;
            }
        m |= sb.overlap_bits(lo, hi) << j;
    }
    (void)b;
    return n < 32 ? m & ((1u << n) - 1) : m;
#else
    (void)sb;
    (void)readable;
    T lo[32], hi[32];
    for (int i = 0; i < n; ++i) {
        T l = range_init_lo<T>(), h = range_init_hi<T>();
        for (const T* r : rows)
            for (int o = 0; o < 2; ++o) {
                const T v = r[i + o];
                l = v < l ? v : l;
                h = v > h ? v : h;
            }
        lo[i] = l;
        hi[i] = h;
    }
    return classify_ranges_scalar(b, lo, hi, n);
#endif
}

}  // namespace kdskip::detail
