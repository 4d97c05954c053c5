// SignalWaiter: pthread_sigmask + sigtimedwait.
#include "daemon/runtime/signals.h"

#include <pthread.h>

#include <cerrno>
#include <ctime>

namespace ego4o::runtime {

SignalWaiter::SignalWaiter() {
  sigemptyset(&set_);
  sigaddset(&set_, SIGINT);
  sigaddset(&set_, SIGTERM);
  pthread_sigmask(SIG_BLOCK, &set_, &old_);
}

SignalWaiter::~SignalWaiter() { pthread_sigmask(SIG_SETMASK, &old_, nullptr); }

std::optional<int> SignalWaiter::wait(std::chrono::milliseconds timeout) {
  timespec ts{};
  ts.tv_sec = static_cast<time_t>(timeout.count() / 1000);
  ts.tv_nsec = static_cast<long>((timeout.count() % 1000) * 1'000'000);
  const int sig = sigtimedwait(&set_, nullptr, &ts);
  if (sig == SIGINT || sig == SIGTERM) return sig;
  return std::nullopt;  // timeout (EAGAIN) or EINTR
}

}  // namespace ego4o::runtime
