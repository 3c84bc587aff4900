// SPDX-License-Identifier: Apache-2.0
#pragma once
// The thread pool under the parallel primitives (util/parallel.hpp): one per
// process, its workers started on first use and kept.
//
// Made to degrade gracefully when cores are busy with other processes:
//  - work is never bound to a thread: a call is cut into chunks that the
//    participants claim one at a time from one atomic counter, and the
//    calling thread claims too, so chunks a descheduled worker never got to
//    are run by the others; a call waits only for chunks already begun;
//  - a waiting thread polls for at most 50 us (kSpin), then sleeps on a
//    futex (std::atomic::wait): a worker that is not running costs nothing,
//    and no thread burns a core another process needs (workers beyond the
//    cores do not poll at all).
#include <cstdint>

namespace kdskip::par::detail {

// Runs chunk(context, c) for every c in [0, chunks) on up to `threads`
// participants (the calling thread and threads - 1 workers) and returns
// when all are done. An exception thrown by a chunk is rethrown here after
// every begun chunk has finished (the first one; chunks not yet begun are
// then skipped). Serial on the calling thread when threads <= 1, chunks <= 1,
// inside a chunk of another call (nesting), or while another thread's call
// holds the pool. chunks < 2^31.
using ChunkFn = void (*)(void* context, std::int64_t chunk);
void run_chunks(int threads, std::int64_t chunks, ChunkFn chunk, void* context);

// The index in [0, threads) of the participant running the calling chunk
// (0 outside any call and in a serial one): what per-thread scratch is
// indexed by. Two chunks of one call that run at the same time have
// different indices.
int this_worker();

// The processors this process may run on (sched_getaffinity), at least 1.
int available_cores();

}  // namespace kdskip::par::detail
