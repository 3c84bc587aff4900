// SPDX-License-Identifier: Apache-2.0
#pragma once
// Stopping cleanly on SIGINT and SIGTERM. While an interrupt::Scope lives, the
// two signals only set a flag (the handler does nothing else: no I/O, no
// allocation); the work checks it between items (a measurement, a frame, a
// slice) and stops, keeping or discarding what it has. When the outermost
// Scope ends, the previous handlers are back, and a signal that came but was
// not taken is delivered again to them (by default: the process ends), so a
// Scope defers a signal, never loses it.
#include <exception>
#include <string>

namespace kdskip::interrupt {

class Scope {
public:
    Scope();
    ~Scope();
    Scope(const Scope&) = delete;
    Scope& operator=(const Scope&) = delete;
};

// The signal (SIGINT or SIGTERM) caught inside the current Scope, or 0.
int pending() noexcept;

// pending(), and if one came, marks it handled: the caller stops and exits
// with exit_status(); the Scope will not deliver it again.
int take() noexcept;

// 128 + signal: 130 for SIGINT, 143 for SIGTERM (as a shell reports them).
constexpr int exit_status(int signal) { return 128 + signal; }

// "SIGINT", "SIGTERM".
std::string signal_name(int signal);

// What a command throws when it stops for a signal, having removed its
// partial output; the CLI reports it and exits with exit_status(signal).
class Interrupted : public std::exception {
public:
    explicit Interrupted(int signal) : signal_(signal) {}
    int signal() const noexcept { return signal_; }
    const char* what() const noexcept override { return "interrupted"; }

private:
    int signal_;
};

// Throws Interrupted (taking the signal) if one is pending.
void check();

}  // namespace kdskip::interrupt
