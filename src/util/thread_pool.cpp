// SPDX-License-Identifier: Apache-2.0
#include "util/thread_pool.hpp"

#include <sched.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <exception>
#include <memory>
#include <mutex>
#include <string>
#include <system_error>
#include <thread>

#include "kdskip/error.hpp"
#include "kdskip/threads.hpp"

namespace kdskip {

void check_threads(int threads, const char* what) {
    if (threads < 1) throw Error(std::string(what) + " must be at least 1, got " + std::to_string(threads));
    if (threads > kMaxThreads)
        throw Error(std::string(what) + " must be at most " + std::to_string(kMaxThreads) + ", got " +
                    std::to_string(threads));
}

int default_threads() { return std::min(par::detail::available_cores(), kMaxThreads); }

namespace par::detail {
namespace {

// How long a thread that waits (a worker for the next call, a caller for
// chunks begun by others) polls before it sleeps: long enough to bridge the
// serial steps between the parallel loops of one rebuild without a futex
// wake-up, short enough that a core another process needs is not held for
// long. (A sleeping worker costs the caller one futex wake per call.)
constexpr auto kSpin = std::chrono::microseconds(50);

void cpu_relax() {
#if defined(__x86_64__) || defined(__i386__)
    __builtin_ia32_pause();
#elif defined(__aarch64__)
    asm volatile("yield");
#endif
}

// Polls until done() for at most kSpin; returns done().
template <class Done>
bool spin_until(Done done) {
    using Clock = std::chrono::steady_clock;
    if (done()) return true;
    const auto until = Clock::now() + kSpin;
    while (true) {
        for (int i = 0; i < 64; ++i) {
            if (done()) return true;
            cpu_relax();
        }
        if (Clock::now() >= until) return done();
    }
}

thread_local int tl_worker = 0;       // this_worker()
thread_local bool tl_inside = false;  // running a chunk: a call from here is nested

// Marks the calling thread as participant `index` of a call while alive.
class Participating {
public:
    explicit Participating(int index) : worker_(tl_worker), inside_(tl_inside) {
        tl_worker = index;
        tl_inside = true;
    }
    ~Participating() {
        tl_worker = worker_;
        tl_inside = inside_;
    }
    Participating(const Participating&) = delete;
    Participating& operator=(const Participating&) = delete;

private:
    int worker_;
    bool inside_;
};

void run_serial(std::int64_t chunks, ChunkFn chunk, void* context) {
    const Participating as(0);
    for (std::int64_t c = 0; c < chunks; ++c) chunk(context, c);
}

// One call at a time. A call is published under a new generation g: claim_
// holds (g << 32 | next chunk), so a worker that wakes late, after its
// call is over, fails to claim (the generation moved on) and never touches
// the call's function or context; the fields of a call are read only after
// a successful claim, and a call does not end (or the next begin) before
// its claimed chunks are done.
class Pool {
public:
    // Never destroyed: workers sleep until the process ends, and no static
    // destructor can run while a chunk still uses the pool.
    static Pool& instance() {
        static Pool* pool = new Pool;
        return *pool;
    }

    void run(int threads, std::int64_t chunks, ChunkFn chunk, void* context) {
        std::unique_lock<std::mutex> busy(dispatch_, std::try_to_lock);
        if (!busy.owns_lock()) {  // another thread's call holds the pool
            run_serial(chunks, chunk, context);
            return;
        }
        const int helpers = int(std::min<std::int64_t>(threads, chunks)) - 1;
        start_workers(helpers);
        fn_.store(chunk, std::memory_order_relaxed);
        context_.store(context, std::memory_order_relaxed);
        chunks_.store(std::uint32_t(chunks), std::memory_order_relaxed);
        done_.store(0, std::memory_order_relaxed);
        failed_.store(false, std::memory_order_relaxed);
        error_ = nullptr;
        const std::uint32_t g = ++generation_;
        claim_.store(std::uint64_t(g) << 32, std::memory_order_release);
        // Only the workers asked: the others sleep on.
        for (int w = 0; w < std::min(helpers, workers_); ++w) {
            wake_[w].generation.store(g, std::memory_order_release);
            wake_[w].generation.notify_one();
        }

        work(g, 0);
        // Only chunks others have begun are left: wait for them.
        const auto n = std::uint32_t(chunks);
        if (!spin_until([&] { return done_.load(std::memory_order_acquire) == n; }))
            for (std::uint32_t d; (d = done_.load(std::memory_order_acquire)) != n;) done_.wait(d, std::memory_order_acquire);
        if (failed_.load(std::memory_order_relaxed)) std::rethrow_exception(error_);
    }

private:
    Pool() = default;

    // Claims the next chunk of generation g, if any.
    bool claim(std::uint32_t g, std::uint32_t& chunk) {
        std::uint64_t c = claim_.load(std::memory_order_acquire);
        while (true) {
            // chunks_ may be a newer call's: then the generation has moved
            // on and the exchange below fails.
            if (std::uint32_t(c >> 32) != g || std::uint32_t(c) >= chunks_.load(std::memory_order_relaxed)) return false;
            if (claim_.compare_exchange_weak(c, c + 1, std::memory_order_acq_rel, std::memory_order_acquire)) {
                chunk = std::uint32_t(c);
                return true;
            }
        }
    }

    // Runs chunks of generation g as participant `index` until none is left.
    void work(std::uint32_t g, int index) {
        const Participating as(index);
        for (std::uint32_t c; claim(g, c);) {
            // Valid until this chunk is counted done: the call waits for it.
            const ChunkFn fn = fn_.load(std::memory_order_relaxed);
            void* const context = context_.load(std::memory_order_relaxed);
            const std::uint32_t chunks = chunks_.load(std::memory_order_relaxed);
            if (!failed_.load(std::memory_order_relaxed)) {
                try {
                    fn(context, c);
                } catch (...) {
                    if (!failed_.exchange(true, std::memory_order_relaxed)) error_ = std::current_exception();
                }
            }
            if (done_.fetch_add(1, std::memory_order_acq_rel) + 1 == chunks) done_.notify_one();
        }
    }

    // Worker `index` is participant index + 1 of every call it is asked to.
    void worker_loop(int index) {
        std::atomic<std::uint32_t>& wake = wake_[index].generation;
        // Workers beyond the cores (more threads asked than there are) go
        // straight to sleep: their polling could only take a core away.
        const bool may_spin = index + 1 < available_cores();
        std::uint32_t seen = 0;
        while (true) {
            if (!may_spin || !spin_until([&] { return wake.load(std::memory_order_acquire) != seen; }))
                while (wake.load(std::memory_order_acquire) == seen) wake.wait(seen, std::memory_order_acquire);
            seen = wake.load(std::memory_order_acquire);
            work(seen, index + 1);
        }
    }

    void start_workers(int count) {
        for (; workers_ < count; ++workers_) {
            try {
                std::thread([this, index = workers_] { worker_loop(index); }).detach();
            } catch (const std::system_error&) {
                // The system has no more threads to give: the ones there are
                // (and the caller) claim every chunk between them.
                break;
            }
        }
    }

    std::mutex dispatch_;  // held by the call in progress
    int workers_ = 0;  // started so far
    std::uint32_t generation_ = 0;
    // Per worker, the newest generation it was asked to: what it waits on.
    struct alignas(64) Wake {
        std::atomic<std::uint32_t> generation{0};
    };
    std::unique_ptr<Wake[]> wake_ = std::make_unique<Wake[]>(std::size_t(kMaxThreads));
    std::atomic<ChunkFn> fn_{nullptr};
    std::atomic<void*> context_{nullptr};
    std::atomic<std::uint32_t> chunks_{0};
    alignas(64) std::atomic<std::uint64_t> claim_{0};
    alignas(64) std::atomic<std::uint32_t> done_{0};
    std::atomic<bool> failed_{false};
    std::exception_ptr error_;  // written by the first failing chunk, before it counts itself done
};

}  // namespace

void run_chunks(int threads, std::int64_t chunks, ChunkFn chunk, void* context) {
    if (chunks <= 0) return;
    if (threads <= 1 || chunks == 1 || tl_inside) {
        run_serial(chunks, chunk, context);
        return;
    }
    if (chunks >= (std::int64_t(1) << 31)) throw Error(ErrorCode::Internal, "parallel call of 2^31 chunks or more");
    Pool::instance().run(std::min(threads, kMaxThreads), chunks, chunk, context);
}

int this_worker() { return tl_worker; }

int available_cores() {
    cpu_set_t set;
    if (sched_getaffinity(0, sizeof(set), &set) == 0) return std::max(1, CPU_COUNT(&set));
    return std::max(1, int(std::thread::hardware_concurrency()));
}

}  // namespace par::detail
}  // namespace kdskip
