// SPDX-License-Identifier: Apache-2.0
#include "util/interrupt.hpp"

#include <signal.h>

#include <atomic>
#include <iterator>
#include <mutex>

namespace kdskip::interrupt {

namespace {

constexpr int kSignals[] = {SIGINT, SIGTERM};

// Written by the handler: lock-free, hence async-signal-safe.
std::atomic<int> caught{0};
static_assert(std::atomic<int>::is_always_lock_free);
std::atomic<bool> taken{false};

std::mutex scopes_mutex;  // guards the two below (never touched by the handler)
int scopes = 0;
struct sigaction previous[std::size(kSignals)];

extern "C" void on_signal(int signal) { caught.store(signal, std::memory_order_relaxed); }

}  // namespace

Scope::Scope() {
    const std::lock_guard lock(scopes_mutex);
    if (scopes++ > 0) return;
    caught.store(0);
    taken.store(false);
    struct sigaction action {};
    action.sa_handler = on_signal;
    sigemptyset(&action.sa_mask);
    action.sa_flags = SA_RESTART;  // reads and writes carry on; the work checks the flag
    for (std::size_t i = 0; i < std::size(kSignals); ++i) {
        ::sigaction(kSignals[i], nullptr, &previous[i]);
        // A signal the process ignores (a background job's SIGINT) stays ignored.
        if (previous[i].sa_handler != SIG_IGN) ::sigaction(kSignals[i], &action, nullptr);
    }
}

Scope::~Scope() {
    const std::lock_guard lock(scopes_mutex);
    if (--scopes > 0) return;
    for (std::size_t i = 0; i < std::size(kSignals); ++i) ::sigaction(kSignals[i], &previous[i], nullptr);
    const int signal = caught.exchange(0);
    if (signal != 0 && !taken.load()) ::raise(signal);  // deferred, not lost: the previous handler's turn
}

int pending() noexcept { return caught.load(std::memory_order_relaxed); }

int take() noexcept {
    const int signal = pending();
    if (signal != 0) taken.store(true);
    return signal;
}

std::string signal_name(int signal) {
    switch (signal) {
        case SIGINT: return "SIGINT";
        case SIGTERM: return "SIGTERM";
        default: return "signal " + std::to_string(signal);
    }
}

void check() {
    if (const int signal = take()) throw Interrupted(signal);
}

}  // namespace kdskip::interrupt
