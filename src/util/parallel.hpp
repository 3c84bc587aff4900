// SPDX-License-Identifier: Apache-2.0
#pragma once
// The few parallel primitives the builders and the renderer are written over
// (Embree style), on kdskip's own thread pool (util/thread_pool.hpp: dynamic
// chunk claiming, the caller works too, waits sleep after a short spin), each
// tested on its own in tests/test_parallel.cpp.
//
// Common to all: `threads` is the most participants (the calling thread
// included); a call made from inside fn (nested) runs serially on the
// calling thread; an exception thrown by fn is rethrown to the caller once
// the chunks begun have finished (later chunks are skipped); this_worker()
// inside fn indexes per-thread scratch of `threads` entries.
#include <algorithm>
#include <cstdint>
#include <vector>

#include "util/thread_pool.hpp"

namespace kdskip::par {

// The index in [0, threads) of the participant running the current
// iteration (0 outside any parallel call).
inline int this_worker() { return detail::this_worker(); }

// fn(i) for i in [begin, end), handed out in chunks of `grain` indices.
// (A grain of about range / (16 * threads) keeps scheduling overhead small.)
template <class Fn>
void parallel_for(std::int64_t begin, std::int64_t end, int threads, Fn&& fn, std::int64_t grain = 1) {
    if (end <= begin) return;
    grain = std::max<std::int64_t>(grain, 1);
    // Serial here, unless nested in a chunk of a participant other than 0:
    // then run_chunks runs it serially as participant 0 of its own.
    if ((threads <= 1 || end - begin <= grain) && this_worker() == 0) {
        for (std::int64_t i = begin; i < end; ++i) fn(i);
        return;
    }
    // At most 2^30 chunks (the pool counts them in 32 bits).
    grain = std::max(grain, (end - begin + (std::int64_t(1) << 30) - 1) >> 30);
    struct Call {
        std::int64_t begin, end, grain;
        Fn& fn;
    } call{begin, end, grain, fn};
    detail::run_chunks(threads, (end - begin + grain - 1) / grain, [](void* context, std::int64_t chunk) {
        Call& c = *static_cast<Call*>(context);
        const std::int64_t first = c.begin + chunk * c.grain, last = std::min(c.end, first + c.grain);
        for (std::int64_t i = first; i < last; ++i) c.fn(i);
    }, &call);
}

// Reduces map(i) over [begin, end) with `combine`, starting from `identity`,
// handing out indices in chunks of `grain`. combine must be associative;
// per-participant partial results are combined in participant order, so the
// result is deterministic for commutative combines.
template <class T, class Map, class Combine>
T parallel_reduce(std::int64_t begin, std::int64_t end, int threads, T identity, Map&& map, Combine&& combine,
                  std::int64_t grain = 1) {
    if (end <= begin) return identity;
    if (threads <= 1 || end - begin <= std::max<std::int64_t>(grain, 1)) {
        T acc = identity;
        for (std::int64_t i = begin; i < end; ++i) acc = combine(acc, map(i));
        return acc;
    }
    std::vector<T> partial(static_cast<std::size_t>(threads), identity);
    parallel_for(
        begin, end, threads,
        [&](std::int64_t i) {
            T& acc = partial[static_cast<std::size_t>(this_worker())];
            acc = combine(acc, map(i));
        },
        grain);
    T acc = identity;
    for (const T& p : partial) acc = combine(acc, p);
    return acc;
}

// In-place exclusive prefix sum; returns the total. Two passes over blocks:
// block sums in parallel, a serial scan of the block sums, then offsets.
template <class T>
T exclusive_scan(std::vector<T>& v, int threads) {
    const std::int64_t n = static_cast<std::int64_t>(v.size());
    const std::int64_t blocks = threads <= 1 || n < 4096 ? 1 : std::min<std::int64_t>(threads * 4, n / 1024);
    const std::int64_t block = (n + blocks - 1) / blocks;
    std::vector<T> sums(static_cast<std::size_t>(blocks) + 1, T{});
    parallel_for(0, blocks, threads, [&](std::int64_t b) {
        T s{};
        for (std::int64_t i = b * block; i < std::min(n, (b + 1) * block); ++i) s += v[i];
        sums[b + 1] = s;
    });
    for (std::int64_t b = 0; b < blocks; ++b) sums[b + 1] += sums[b];
    parallel_for(0, blocks, threads, [&](std::int64_t b) {
        T s = sums[b];
        for (std::int64_t i = b * block; i < std::min(n, (b + 1) * block); ++i) {
            T x = v[i];
            v[i] = s;
            s += x;
        }
    });
    return sums[blocks];
}

// A chunk size giving each thread about 16 chunks of [0, n).
inline std::int64_t grain_for(std::int64_t n, int threads) {
    return std::max<std::int64_t>(1, n / (16 * std::int64_t(std::max(threads, 1))));
}

}  // namespace kdskip::par
