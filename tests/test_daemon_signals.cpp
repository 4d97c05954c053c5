// SignalWaiter in forked children (signal masks and dispositions are per process): SIGINT/SIGTERM/SIGHUP wait as
// values, a second Ctrl-C after allow_forced_quit() kills, and a signal ignored at start (nohup) stays ignored.
#include <catch2/catch.hpp>

#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <functional>

#include "daemon/runtime/signals.h"

using ego4o::runtime::SignalWaiter;
using namespace std::chrono_literals;

namespace {

// Runs `body` in a child process and returns its wait status. The child only makes signal calls and _exit()s,
// which is safe after fork() in a process that may have other threads.
int in_child(const std::function<int()>& body) {
  const pid_t pid = ::fork();
  REQUIRE(pid >= 0);
  if (pid == 0) ::_exit(body());
  int status = 0;
  REQUIRE(::waitpid(pid, &status, 0) == pid);
  return status;
}

}  // namespace

TEST_CASE("SIGINT, SIGTERM and SIGHUP are waited for as values and never run a handler", "[daemon][signals]") {
  for (const int sig : {SIGINT, SIGTERM, SIGHUP}) {
    INFO("signal " << sig);
    const int status = in_child([sig] {
      ::signal(sig, SIG_DFL);  // whatever the test runner inherited (a background job ignores SIGINT)
      SignalWaiter w;
      if (w.wait(10ms)) return 2;  // nothing pending yet
      ::raise(sig);                // blocked: stays pending instead of killing
      const auto got = w.wait(1000ms);
      return got && *got == sig ? 0 : 3;
    });
    REQUIRE(WIFEXITED(status));
    CHECK(WEXITSTATUS(status) == 0);
  }
}

TEST_CASE("after the first Ctrl-C, a second one kills at once; SIGPIPE is ignored meanwhile", "[daemon][signals]") {
  int fds[2];
  REQUIRE(::pipe(fds) == 0);
  const int status = in_child([&fds] {
    ::signal(SIGINT, SIG_DFL);
    SignalWaiter w;
    ::raise(SIGPIPE);  // ignored while the waiter lives (a closed pipe is an EPIPE error, not a kill)
    ::raise(SIGINT);
    if (!w.wait(1000ms)) return 2;
    const char first = 'w';  // the first Ctrl-C was a value, not a kill
    if (::write(fds[1], &first, 1) != 1) return 3;
    w.allow_forced_quit();  // the orderly stop begins
    ::raise(SIGINT);        // the user presses again
    return 4;               // not reached: the default action ends the process
  });
  ::close(fds[1]);
  char got = 0;
  CHECK(::read(fds[0], &got, 1) == 1);
  CHECK(got == 'w');
  ::close(fds[0]);
  REQUIRE(WIFSIGNALED(status));
  CHECK(WTERMSIG(status) == SIGINT);
}

TEST_CASE("a second SIGTERM or SIGHUP during the stop is answered, not a kill when the waiter goes",
          "[daemon][signals]") {
  const int status = in_child([] {
    ::signal(SIGTERM, SIG_DFL);
    ::signal(SIGHUP, SIG_DFL);
    {
      SignalWaiter w;
      ::raise(SIGHUP);
      if (!w.wait(1000ms)) return 2;  // the stop begins
      ::raise(SIGHUP);                // the shell re-sends it
      ::raise(SIGTERM);
    }  // the mask is restored here
    return 0;
  });
  REQUIRE(WIFEXITED(status));
  CHECK(WEXITSTATUS(status) == 0);
}

TEST_CASE("a signal ignored at start (nohup's SIGHUP, a background job's SIGINT) stays ignored", "[daemon][signals]") {
  for (const int sig : {SIGINT, SIGHUP}) {
    INFO("signal " << sig);
    const int status = in_child([sig] {
      ::signal(sig, SIG_IGN);
      {
        SignalWaiter w;
        w.allow_forced_quit();
        ::raise(sig);
        if (w.wait(50ms)) return 2;  // neither pending for the waiter...
      }
      ::raise(sig);  // ...nor, with the waiter gone and its disposition back, a kill
      return 0;
    });
    REQUIRE(WIFEXITED(status));
    CHECK(WEXITSTATUS(status) == 0);
  }
}
