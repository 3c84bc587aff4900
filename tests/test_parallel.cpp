// SPDX-License-Identifier: Apache-2.0
#include <gtest/gtest.h>

#include <atomic>
#include <numeric>
#include <random>

#include "util/parallel.hpp"

namespace kdskip {
namespace {

TEST(Parallel, ForVisitsEveryIndexOnce) {
    for (int threads : {1, 2, 3, 8})
        for (std::int64_t n : {0, 1, 7, 1000}) {
            std::vector<std::atomic<int>> hits(static_cast<std::size_t>(n));
            par::parallel_for(0, n, threads, [&](std::int64_t i) { hits[std::size_t(i)]++; }, 3);
            for (auto& h : hits) EXPECT_EQ(h.load(), 1);
        }
}

TEST(Parallel, ReduceEqualsSerial) {
    for (int threads : {1, 2, 5})
        for (std::int64_t n : {0, 1, 2, 999}) {
            auto sum = par::parallel_reduce<std::int64_t>(
                0, n, threads, 0, [](std::int64_t i) { return i * i; }, [](std::int64_t a, std::int64_t b) { return a + b; });
            EXPECT_EQ(sum, n > 0 ? (n - 1) * n * (2 * n - 1) / 6 : 0);
            auto mx = par::parallel_reduce<std::int64_t>(
                0, n, threads, -1, [](std::int64_t i) { return (i * 7919) % 1000; },
                [](std::int64_t a, std::int64_t b) { return std::max(a, b); });
            std::int64_t expect = -1;
            for (std::int64_t i = 0; i < n; ++i) expect = std::max(expect, (i * 7919) % 1000);
            EXPECT_EQ(mx, expect);
        }
}

TEST(Parallel, ExclusiveScanEqualsSerial) {
    std::mt19937 rng(3);
    for (int threads : {1, 2, 4})
        for (std::size_t n : {0, 1, 100, 4095, 4096, 100001}) {
            std::vector<std::uint32_t> v(n);
            for (auto& x : v) x = rng() % 100;
            std::vector<std::uint32_t> expect(n);
            std::exclusive_scan(v.begin(), v.end(), expect.begin(), 0u);
            const std::uint32_t total = std::accumulate(v.begin(), v.end(), 0u);
            EXPECT_EQ(par::exclusive_scan(v, threads), total);
            EXPECT_EQ(v, expect);
        }
}

}  // namespace
}  // namespace kdskip
