// SIGINT/SIGTERM as values to wait for (sigtimedwait), not handlers: no global state, no async-signal hazards.
#pragma once

#include <chrono>
#include <optional>

#include <signal.h>

namespace ego4o::runtime {

// Blocks SIGINT and SIGTERM in the constructing thread; threads created afterwards inherit the
// mask, so the signals stay pending for wait(). Construct it first, before any thread exists
// (the ZeroMQ context starts I/O threads). The destructor restores the previous mask.
class SignalWaiter {
 public:
  SignalWaiter();
  ~SignalWaiter();
  SignalWaiter(const SignalWaiter&) = delete;
  SignalWaiter& operator=(const SignalWaiter&) = delete;

  // The signal number if SIGINT or SIGTERM arrived within `timeout`.
  std::optional<int> wait(std::chrono::milliseconds timeout);

 private:
  sigset_t set_{};
  sigset_t old_{};
};

}  // namespace ego4o::runtime
