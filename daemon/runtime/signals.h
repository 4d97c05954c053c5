// SIGINT/SIGTERM/SIGHUP as values to wait for (sigtimedwait), not handlers: no global state, no async-signal hazards.
#pragma once

#include <chrono>
#include <optional>

#include <signal.h>

namespace ego4o::runtime {

// Blocks SIGINT, SIGTERM and SIGHUP in the constructing thread (each one that is not ignored at that moment:
// nohup's SIGHUP, a background job's SIGINT stay ignored), and ignores SIGPIPE while it lives; threads
// created afterwards inherit the mask, so the signals stay pending for wait(). Construct it first, before
// any thread exists (the ZeroMQ context starts I/O threads). The destructor restores the previous mask.
class SignalWaiter {
 public:
  SignalWaiter();
  ~SignalWaiter();
  SignalWaiter(const SignalWaiter&) = delete;
  SignalWaiter& operator=(const SignalWaiter&) = delete;

  // The signal number if SIGINT, SIGTERM or SIGHUP arrived within `timeout`.
  std::optional<int> wait(std::chrono::milliseconds timeout);

  // Unblocks SIGINT in the calling thread with its default action, so that a second Ctrl-C during
  // the orderly shutdown kills the process (the usual "press again to force"). Other threads keep it
  // blocked, so the kernel delivers it to this one.
  void allow_forced_quit();

 private:
  sigset_t set_{};
  sigset_t old_{};
  struct sigaction old_pipe_ {};
  struct sigaction old_int_ {};
  bool forced_quit_armed_ = false;
};

}  // namespace ego4o::runtime
