// SPDX-License-Identifier: Apache-2.0
// The few vector helpers kdskip's Highway kernels share, beyond Highway's own
// ops (1.0.3): one definition per SIMD target, in kdskip::HWY_NAMESPACE.
// Include it from kernels (-inl.h files) or from translation units that
// hwy/foreach_target.h compiles for each target (see util/simd.hpp).

// Per-target include guard (Highway's toggle idiom).
#if defined(KDSKIP_UTIL_SIMD_OPS_INL_H_) == defined(HWY_TARGET_TOGGLE)
#ifdef KDSKIP_UTIL_SIMD_OPS_INL_H_
#undef KDSKIP_UTIL_SIMD_OPS_INL_H_
#else
#define KDSKIP_UTIL_SIMD_OPS_INL_H_
#endif

#include <hwy/highway.h>

#include <cstdint>

HWY_BEFORE_NAMESPACE();
namespace kdskip::HWY_NAMESPACE {

namespace hn = hwy::HWY_NAMESPACE;

// Lane i of a mask as bit i (up to 64 lanes): movemask on x86, a k-register
// on AVX-512, the one lane on the scalar target.
template <class D>
HWY_INLINE std::uint64_t mask_bits(D d, hn::Mask<D> m) {
    std::uint64_t bits = 0;  // StoreMaskBits writes the lanes' bytes, little-endian
    hn::StoreMaskBits(d, m, reinterpret_cast<std::uint8_t*>(&bits));
    return bits;
}

// a <= b per lane. (Highway 1.0.3 has <= for floating-point lanes only; for
// integers min(a, b) == a is two instructions, as a compiler would emit.)
template <class V>
HWY_INLINE auto less_equal(V a, V b) {
    if constexpr (hwy::IsFloat<hn::TFromV<V>>())
        return a <= b;
    else
        return hn::Eq(hn::Min(a, b), a);
}

// v < acc ? v : acc per lane (v > acc ? v : acc): a NaN v leaves acc as it
// was, on every target (Highway's Min and Max do not promise that).
template <class V>
HWY_INLINE V keep_min(V v, V acc) {
    if constexpr (hwy::IsFloat<hn::TFromV<V>>())
        return hn::IfThenElse(hn::Lt(v, acc), v, acc);
    else
        return hn::Min(v, acc);
}
template <class V>
HWY_INLINE V keep_max(V v, V acc) {
    if constexpr (hwy::IsFloat<hn::TFromV<V>>())
        return hn::IfThenElse(hn::Gt(v, acc), v, acc);
    else
        return hn::Max(v, acc);
}

}  // namespace kdskip::HWY_NAMESPACE
HWY_AFTER_NAMESPACE();

#endif  // per-target include guard
