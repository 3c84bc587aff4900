// SPDX-License-Identifier: Apache-2.0
#pragma once
// One SIMD layer for every kernel: Google Highway with dynamic dispatch.
//
// A kernel is written once, in a translation unit that Highway's
// foreach_target.h compiles for every target kdskip ships (the portable
// baseline and x86's AVX2 and AVX-512 where the compiler can), and called
// through HWY_DYNAMIC_DISPATCH, which picks the best target the CPU has at
// run time. So the default build runs on any x86-64 and uses AVX2 /
// AVX-512 where present.
//
// KDSKIP_SIMD=baseline in the environment forces the portable baseline
// (tests run the whole suite that way, so the fallbacks are tested in the
// default build); KDSKIP_SIMD=best (or unset) lets the CPU decide; a
// target's name (avx2, sse4, avx3, scalar: any the CPU runs, any case) caps
// dispatch at that target, for benchmarks and tests of one target.
#include <string>

namespace kdskip::simd {

// Applies KDSKIP_SIMD once per process; cheap after the first call. Every
// function that dispatches calls it before HWY_DYNAMIC_DISPATCH. Throws
// kdskip::Error for a value other than "", "best", "baseline" or the name of a
// compiled target the CPU runs.
void init();

// The target dispatch uses now, as Highway names it ("AVX2", "SCALAR", ...).
std::string target_name();

}  // namespace kdskip::simd
