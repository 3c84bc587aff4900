// SPDX-License-Identifier: Apache-2.0
#include <gtest/gtest.h>

#include <atomic>
#include <numeric>
#include <random>
#include <stdexcept>
#include <thread>

#include "kdskip/builder.hpp"
#include "kdskip/error.hpp"
#include "kdskip/render.hpp"
#include "util/parallel.hpp"

namespace kdskip {
namespace {

TEST(Parallel, ForVisitsEveryIndexOnce) {
    for (int threads : {1, 2, 3, 8, 256})
        for (std::int64_t n : {0, 1, 7, 1000})
            for (std::int64_t grain : {1, 3, 5000}) {
                std::vector<std::atomic<int>> hits(static_cast<std::size_t>(n));
                par::parallel_for(0, n, threads, [&](std::int64_t i) { hits[std::size_t(i)]++; }, grain);
                for (auto& h : hits) EXPECT_EQ(h.load(), 1) << threads << " threads, n " << n << ", grain " << grain;
            }
}

TEST(Parallel, EmptyAndOneElementRanges) {
    for (int threads : {1, 4}) {
        int calls = 0;
        par::parallel_for(5, 5, threads, [&](std::int64_t) { ++calls; });
        par::parallel_for(5, 2, threads, [&](std::int64_t) { ++calls; });  // end before begin: nothing
        EXPECT_EQ(calls, 0);
        std::int64_t seen = -1;
        par::parallel_for(41, 42, threads, [&](std::int64_t i) { seen = i; });
        EXPECT_EQ(seen, 41);
        auto plus = [](std::int64_t a, std::int64_t b) { return a + b; };
        EXPECT_EQ(par::parallel_reduce<std::int64_t>(3, 3, threads, 17, [](std::int64_t i) { return i; }, plus), 17);
        EXPECT_EQ(par::parallel_reduce<std::int64_t>(3, 4, threads, 0, [](std::int64_t i) { return 10 * i; }, plus), 30);
        std::vector<int> none, one{9};
        EXPECT_EQ(par::exclusive_scan(none, threads), 0);
        EXPECT_EQ(par::exclusive_scan(one, threads), 9);
        EXPECT_EQ(one, std::vector<int>{0});
    }
}

// Per-participant scratch is what this_worker() is for: it stays below the
// call's thread count, and no two chunks running at once share an index.
TEST(Parallel, WorkerIndexIsBelowThreadsAndExclusive) {
    for (int threads : {2, 3, 16}) {
        std::vector<std::atomic<int>> busy(static_cast<std::size_t>(threads));
        std::atomic<int> bad{0};
        par::parallel_for(0, 2000, threads, [&](std::int64_t) {
            const int w = par::this_worker();
            if (w < 0 || w >= threads) {
                ++bad;
                return;
            }
            if (busy[std::size_t(w)].exchange(1)) ++bad;
            for (int k = 0; k < 200; ++k) asm volatile("");  // hold the slot a moment
            busy[std::size_t(w)] = 0;
        });
        EXPECT_EQ(bad.load(), 0) << threads << " threads";
        EXPECT_EQ(par::this_worker(), 0);  // outside any call
    }
}

// A call from inside fn runs serially on the calling thread, as participant
// 0 of its own (so that scratch of its own thread count fits), and the
// outer participant's index is back once it returns.
TEST(Parallel, NestedCallsRunAndKeepIndices) {
    constexpr int kThreads = 4;
    constexpr std::int64_t kOuter = 64, kInner = 100;
    std::vector<std::int64_t> sums(kOuter, 0);
    std::atomic<int> bad{0};
    par::parallel_for(0, kOuter, kThreads, [&](std::int64_t i) {
        const int outer = par::this_worker();
        std::vector<std::int64_t> scratch(2, 0);  // of the inner call's 2 threads
        par::parallel_for(0, kInner, 2, [&](std::int64_t j) {
            if (par::this_worker() >= 2) ++bad;
            scratch[std::size_t(par::this_worker())] += j;
        });
        sums[std::size_t(i)] = par::parallel_reduce<std::int64_t>(
                                   0, kInner, kThreads, 0, [](std::int64_t j) { return j; },
                                   [](std::int64_t a, std::int64_t b) { return a + b; }) +
                               scratch[0] + scratch[1];
        if (par::this_worker() != outer) ++bad;
    });
    EXPECT_EQ(bad.load(), 0);
    for (std::int64_t s : sums) EXPECT_EQ(s, 2 * kInner * (kInner - 1) / 2);
}

// An exception thrown by fn, on any participant, reaches the caller (the
// first one, as thrown), and the pool serves the next call as before.
TEST(Parallel, ExceptionsReachTheCaller) {
    for (int threads : {1, 2, 8})
        for (std::int64_t bad_index : {0, 7, 999}) {
            std::atomic<int> ran{0};
            try {
                par::parallel_for(0, 1000, threads, [&](std::int64_t i) {
                    ++ran;
                    if (i == bad_index) throw Error("index " + std::to_string(i));
                });
                ADD_FAILURE() << "no exception";
            } catch (const Error& e) {
                EXPECT_EQ(std::string(e.what()), "index " + std::to_string(bad_index));
            }
            EXPECT_GE(ran.load(), 1);
            EXPECT_THROW(par::parallel_reduce<int>(
                             0, 100, threads, 0,
                             [](std::int64_t i) -> int {
                                 if (i == 50) throw std::runtime_error("map");
                                 return 1;
                             },
                             [](int a, int b) { return a + b; }),
                         std::runtime_error);
            // Thrown from a nested call.
            EXPECT_THROW(par::parallel_for(0, 10, threads,
                                           [&](std::int64_t) {
                                               par::parallel_for(0, 10, threads, [](std::int64_t j) {
                                                   if (j == 3) throw std::logic_error("nested");
                                               });
                                           }),
                         std::logic_error);
            std::vector<std::atomic<int>> hits(500);
            par::parallel_for(0, 500, threads, [&](std::int64_t i) { hits[std::size_t(i)]++; });
            for (auto& h : hits) EXPECT_EQ(h.load(), 1);
        }
}

// Calls from several threads at once (one holds the pool, the others run
// serially) all complete, each with its own result.
TEST(Parallel, ConcurrentCallersAllComplete) {
    constexpr int kCallers = 4;
    std::vector<std::int64_t> got(kCallers, 0);
    std::vector<std::thread> callers;
    for (int c = 0; c < kCallers; ++c)
        callers.emplace_back([&, c] {
            for (int round = 0; round < 50; ++round)
                got[std::size_t(c)] += par::parallel_reduce<std::int64_t>(
                    0, 1000 + c, 3, 0, [](std::int64_t i) { return i; },
                    [](std::int64_t a, std::int64_t b) { return a + b; }, 7);
        });
    for (auto& t : callers) t.join();
    for (int c = 0; c < kCallers; ++c) EXPECT_EQ(got[std::size_t(c)], 50 * std::int64_t(1000 + c) * (999 + c) / 2);
}

// The most threads a call takes, each index visited once; one more is a
// bad argument wherever a thread count is taken.
TEST(Parallel, ThreadCountIsCappedAtKMaxThreads) {
    std::vector<std::atomic<int>> hits(4 * kMaxThreads);
    par::parallel_for(0, std::int64_t(hits.size()), kMaxThreads, [&](std::int64_t i) { hits[std::size_t(i)]++; });
    for (auto& h : hits) EXPECT_EQ(h.load(), 1);
    EXPECT_NO_THROW(check_threads(kMaxThreads));
    for (int bad : {0, -1, kMaxThreads + 1, 100000}) {
        EXPECT_THROW(check_threads(bad), Error) << bad;
        EXPECT_THROW(make_builder("fast", bad), Error) << bad;
        const Volume v = Volume::zeros({4, 4, 4}, ScalarType::UInt8);
        EXPECT_THROW(Renderer(v, Skip::KdTree, bad), Error) << bad;
    }
    try {
        check_threads(kMaxThreads + 1);
    } catch (const Error& e) {
        EXPECT_EQ(e.code(), ErrorCode::Argument);
        EXPECT_EQ(std::string(e.what()), "threads must be at most " + std::to_string(kMaxThreads) + ", got " +
                                             std::to_string(kMaxThreads + 1));
    }
    EXPECT_GE(default_threads(), 1);
    EXPECT_LE(default_threads(), kMaxThreads);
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
    for (int threads : {1, 2, 4, 64})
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
