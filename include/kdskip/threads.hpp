// SPDX-License-Identifier: Apache-2.0
#pragma once
// Thread counts: what every `threads` argument of kdskip (make_builder,
// Renderer, procedural::resample, the CLI's --threads, Python's threads=)
// accepts. kdskip runs its parallel loops on its own thread pool, whose
// waiting threads sleep instead of spinning, so that a loaded machine slows a
// rebuild down gracefully; nothing in the environment (OMP_*) changes that.
namespace kdskip {

// The most threads a call accepts; more are an error (kdskip::Error, code
// Argument), not clamped. Fixed rather than a multiple of the cores, so that
// a command line valid on one machine is valid on every other; far more
// than any one machine has cores (extra threads only share them).
inline constexpr int kMaxThreads = 1024;

// Throws kdskip::Error unless 1 <= threads <= kMaxThreads; the message names
// the argument `what` ("threads must be at most 1024, got 5000").
void check_threads(int threads, const char* what = "threads");

// Threads used unless a number is asked for: the processors this process
// may run on (its CPU affinity), at least 1.
int default_threads();

}  // namespace kdskip
