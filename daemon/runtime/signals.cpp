// SignalWaiter: pthread_sigmask + sigtimedwait.
#include "daemon/runtime/signals.h"

#include <pthread.h>

#include <cerrno>
#include <ctime>

namespace ego4o::runtime {

SignalWaiter::SignalWaiter() {
  sigemptyset(&set_);
  // SIGHUP: the terminal went away; stop cleanly, so the recording gets its footer. A signal that is ignored
  // when we start stays ignored: nohup ignores SIGHUP and a script's background job SIGINT, so that closing the
  // terminal or pressing Ctrl-C on the script leaves the daemon running. Blocking it would undo that, since Linux
  // keeps a blocked signal pending (for sigtimedwait) even while its action is SIG_IGN.
  for (const int sig : {SIGINT, SIGTERM, SIGHUP}) {
    struct sigaction current {};
    sigaction(sig, nullptr, &current);
    if (current.sa_handler != SIG_IGN) sigaddset(&set_, sig);
  }
  pthread_sigmask(SIG_BLOCK, &set_, &old_);
  // A write to a closed pipe (stderr piped into a pager that quit) must be an EPIPE error, not a kill.
  struct sigaction ignore {};
  ignore.sa_handler = SIG_IGN;
  sigemptyset(&ignore.sa_mask);
  sigaction(SIGPIPE, &ignore, &old_pipe_);
}

SignalWaiter::~SignalWaiter() {
  // A second SIGTERM or SIGHUP during the stop (bash re-sends SIGHUP to its jobs on hang-up) is still pending;
  // unblocking it would kill the process at its default action after a clean stop. It has been answered.
  const timespec zero{};
  while (sigtimedwait(&set_, nullptr, &zero) > 0) {
  }
  if (forced_quit_armed_) sigaction(SIGINT, &old_int_, nullptr);
  sigaction(SIGPIPE, &old_pipe_, nullptr);
  pthread_sigmask(SIG_SETMASK, &old_, nullptr);
}

std::optional<int> SignalWaiter::wait(std::chrono::milliseconds timeout) {
  timespec ts{};
  ts.tv_sec = static_cast<time_t>(timeout.count() / 1000);
  ts.tv_nsec = static_cast<long>((timeout.count() % 1000) * 1'000'000);
  const int sig = sigtimedwait(&set_, nullptr, &ts);
  if (sig == SIGINT || sig == SIGTERM || sig == SIGHUP) return sig;
  return std::nullopt;  // timeout (EAGAIN) or EINTR
}

void SignalWaiter::allow_forced_quit() {
  // Not in the set: SIGINT was ignored at start (a script's background job), and stays so.
  if (forced_quit_armed_ || !sigismember(&set_, SIGINT)) return;
  sigaction(SIGINT, nullptr, &old_int_);
  forced_quit_armed_ = true;
  struct sigaction dfl {};
  dfl.sa_handler = SIG_DFL;
  sigemptyset(&dfl.sa_mask);
  sigaction(SIGINT, &dfl, nullptr);
  sigset_t intr;
  sigemptyset(&intr);
  sigaddset(&intr, SIGINT);
  pthread_sigmask(SIG_UNBLOCK, &intr, nullptr);
}

}  // namespace ego4o::runtime
