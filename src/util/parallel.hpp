// SPDX-License-Identifier: Apache-2.0
#pragma once
// The few parallel primitives the builders are written over (Embree style),
// on top of OpenMP, each tested on its own in tests/test_parallel.cpp.
#include <omp.h>

#include <algorithm>
#include <cstdint>
#include <vector>

namespace kdskip::par {

// fn(i) for i in [begin, end), dynamically scheduled in chunks of `grain`.
// (A grain of about range / (16 * threads) keeps scheduling overhead small.)
template <class Fn>
void parallel_for(std::int64_t begin, std::int64_t end, int threads, Fn&& fn, std::int64_t grain = 1) {
    if (end <= begin) return;
    if (threads <= 1 || end - begin <= grain) {
        for (std::int64_t i = begin; i < end; ++i) fn(i);
        return;
    }
#pragma omp parallel for num_threads(threads) schedule(dynamic, grain)
    for (std::int64_t i = begin; i < end; ++i) fn(i);
}

// Reduces map(i) over [begin, end) with `combine`, starting from `identity`,
// handing out indices in chunks of `grain`. combine must be associative;
// per-thread partial results are combined in thread order, so the result is
// deterministic for commutative combines.
template <class T, class Map, class Combine>
T parallel_reduce(std::int64_t begin, std::int64_t end, int threads, T identity, Map&& map, Combine&& combine,
                  std::int64_t grain = 1) {
    if (end <= begin) return identity;
    if (threads <= 1 || end - begin <= grain) {
        T acc = identity;
        for (std::int64_t i = begin; i < end; ++i) acc = combine(acc, map(i));
        return acc;
    }
    std::vector<T> partial(static_cast<std::size_t>(threads), identity);
#pragma omp parallel num_threads(threads)
    {
        T acc = identity;
#pragma omp for schedule(dynamic, grain) nowait
        for (std::int64_t i = begin; i < end; ++i) acc = combine(acc, map(i));
        partial[static_cast<std::size_t>(omp_get_thread_num())] = acc;
    }
    T acc = identity;
    for (const T& p : partial) acc = combine(acc, p);
    return acc;
}

// In-place exclusive prefix sum; returns the total. Two passes over blocks:
// block sums in parallel, a serial scan of the block sums, then offsets.
template <class T>
T exclusive_scan(std::vector<T>& v, int threads) {
    const std::int64_t n = static_cast<std::int64_t>(v.size());
    const std::int64_t blocks = threads <= 1 || n < 4096 ? 1 : threads * 4;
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

}  // namespace kdskip::par

namespace kdskip::par {

// A chunk size giving each thread about 16 chunks of [0, n).
inline std::int64_t grain_for(std::int64_t n, int threads) {
    return std::max<std::int64_t>(1, n / (16 * std::int64_t(std::max(threads, 1))));
}

}  // namespace kdskip::par
