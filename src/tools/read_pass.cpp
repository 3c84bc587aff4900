// SPDX-License-Identifier: Apache-2.0
// The read pass (read_pass.hpp), compiled once per SIMD target by
// hwy/foreach_target.h and dispatched once per pass, as the classification is.
#undef HWY_TARGET_INCLUDE
#define HWY_TARGET_INCLUDE "tools/read_pass.cpp"
#include <hwy/foreach_target.h>  // IWYU pragma: keep

#include <hwy/highway.h>

#include <algorithm>
#include <vector>

#include "tools/read_pass.hpp"
#include "util/parallel.hpp"
#include "util/simd_ops-inl.h"

HWY_BEFORE_NAMESPACE();
namespace kdskip::HWY_NAMESPACE {

// The work per row segment of n values: their maximum, compared once, with
// the classification's loads (vectors of up to 32 lanes) where n >= 32.
template <class T>
HWY_INLINE std::int64_t read_max(const T* p, int n) {
    const hn::CappedTag<T, 32> d;
    if (n >= 32) {
        auto m = hn::LoadU(d, p);
        for (std::size_t j = hn::MaxLanes(d); j < 32; j += hn::MaxLanes(d)) m = keep_max(hn::LoadU(d, p + j), m);
        return std::int64_t(mask_bits(d, hn::Ne(m, hn::Zero(d))) != 0 || p[n - 1] != T(0));
    }
    T r = p[0];
    for (int i = 1; i < n; ++i) r = p[i] > r ? p[i] : r;
    return std::int64_t(r != T(0));
}

template <class T>
std::int64_t read_pass(const Volume& volume, Mode mode, const ClassifiedBlocks& cb) {
    const T* v = volume.as<T>();
    const Dims& d = volume.dims();
    const std::int64_t overlap = mode == Mode::Voxel ? 0 : 1;
    const std::int64_t columns = cb.blocks[1] * cb.blocks[2];
    std::vector<std::vector<std::int32_t>> lists(std::size_t(std::max(1, cb.threads)));
    return par::parallel_reduce<std::int64_t>(
        0, columns, cb.threads, 0,
        [&](std::int64_t column) {
            const std::int64_t by = column % cb.blocks[1], bz = column / cb.blocks[1];
            std::int64_t acc = 0;
            auto& classified = lists[std::size_t(par::this_worker())];
            classified.clear();
            for (std::int64_t bx = 0; bx < cb.blocks[0]; ++bx)
                if (cb.classified[std::size_t(column * cb.blocks[0] + bx)]) classified.push_back(std::int32_t(bx));
            if (classified.empty()) return acc;
            const std::int64_t z1 = std::min(d[2], (bz + 1) * cb.block_cells[2] + overlap);
            const std::int64_t y1 = std::min(d[1], (by + 1) * cb.block_cells[1] + overlap);
            for (std::int64_t z = bz * cb.block_cells[2]; z < z1; ++z)
                for (std::int64_t y = by * cb.block_cells[1]; y < y1; ++y) {
                    const T* row = v + (z * d[1] + y) * d[0];
                    for (const std::int32_t bx : classified) {
                        const std::int64_t x0 = bx * cb.block_cells[0], x1 = std::min(d[0], x0 + cb.block_cells[0] + overlap);
                        acc += read_max(row + x0, int(x1 - x0));
                    }
                }
            return acc;
        },
        [](std::int64_t a, std::int64_t b) { return a + b; }, par::grain_for(columns, cb.threads));
}

std::int64_t ReadPass(const Volume& volume, Mode mode, const ClassifiedBlocks& blocks) {
    return dispatch_scalar(volume.type(), [&](auto t) { return read_pass<decltype(t)>(volume, mode, blocks); });
}

}  // namespace kdskip::HWY_NAMESPACE
HWY_AFTER_NAMESPACE();

#if HWY_ONCE
#include "kdskip/error.hpp"
#include "util/simd.hpp"
#include "util/timer.hpp"

namespace kdskip {
HWY_EXPORT(ReadPass);

namespace tools {

double read_pass_ms(const Volume& volume, Mode mode, const ClassifiedBlocks& blocks) {
    if (std::int64_t(blocks.classified.size()) != blocks.blocks[0] * blocks.blocks[1] * blocks.blocks[2])
        throw Error("read pass: the classified blocks do not describe a grid");
    simd::init();
    Stopwatch watch;
    const std::int64_t sum = HWY_DYNAMIC_DISPATCH(ReadPass)(volume, mode, blocks);
    const double ms = watch.ms();
    // Use the result so the reads cannot be optimized away.
    volatile std::int64_t sink = sum;
    (void)sink;
    return ms;
}

}  // namespace tools
}  // namespace kdskip
#endif  // HWY_ONCE
