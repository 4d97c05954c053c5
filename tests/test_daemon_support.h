// Helpers of the daemon tests: configs with per-test ports, an in-process daemon thread, subscribers, control clients,
// child processes.
#pragma once

#include <catch2/catch.hpp>

#include <arpa/inet.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <signal.h>
#include <spawn.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <fmt/format.h>
#include <atomic>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <functional>
#include <memory>
#include <mutex>
#include <optional>
#include <sstream>
#include <string>
#include <thread>
#include <vector>
#include <zmq.hpp>

#include "daemon/daemon_config.h"
#include "daemon/runtime/daemon_run.h"
#include "daemon/runtime/runtime.h"
#include "proto/ego4o.pb.h"
#include "tests/test_support.h"

extern char** environ;

namespace ego4o::test {

// A daemon config on loopback with ports the OS picks (tcp://127.0.0.1:0; the test asks the
// Runtime which), so in-process tests never collide with another run of the suite; the kinematic
// estimator, quiet logs, `publish_extra` keys in the publish section and `extra` YAML appended
// (top-level sections not listed here: stream, imu, record ...).
inline std::string daemon_yaml(const std::string& publish_extra, const std::string& extra) {
  return fmt::format(
      "log_level: warn\n"
      "model:\n  kind: kinematic\n"
      "publish:\n"
      "  pub_endpoint: tcp://127.0.0.1:0\n"
      "  control_endpoint: tcp://127.0.0.1:0\n"
      "  linger_ms: 200\n"
      "{}"
      "{}",
      publish_extra, extra);
}

// The port of a resolved tcp endpoint ("tcp://127.0.0.1:41234" -> 41234).
inline int port_of(const std::string& endpoint) { return std::stoi(endpoint.substr(endpoint.rfind(':') + 1)); }

// A TCP port on 127.0.0.1 that is free now (bound to port 0 and closed again): for child daemons,
// whose endpoints must be known before they start. Another process could take it in between;
// the kernel hands out ephemeral ports round-robin, so that is unlikely within a test.
inline int free_port() {
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  REQUIRE(fd >= 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  a.sin_port = 0;
  REQUIRE(::bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof a) == 0);
  socklen_t len = sizeof a;
  REQUIRE(::getsockname(fd, reinterpret_cast<sockaddr*>(&a), &len) == 0);
  ::close(fd);
  return ntohs(a.sin_port);
}

// A PUB and a control endpoint on free ports.
struct Endpoints {
  std::string pub;
  std::string ctl;
};
inline Endpoints free_endpoints() {
  return {fmt::format("tcp://127.0.0.1:{}", free_port()), fmt::format("tcp://127.0.0.1:{}", free_port())};
}

// temp_dir() with this process's id in the name, so two runs of the suite never share files.
inline std::filesystem::path daemon_temp_dir(const std::string& name) {
  return temp_dir(name + "_" + std::to_string(::getpid()));
}

// One published message, decoded by topic.
struct Received {
  std::string topic;
  std::string payload;
  std::chrono::steady_clock::time_point at;
};

// A SUB socket read by a background thread until stop(); messages are kept in arrival order.
class Subscriber {
 public:
  Subscriber(zmq::context_t& ctx, const std::string& endpoint, std::vector<std::string> topics = {""},
             int rcvhwm = 100000)
      : sock_(ctx, zmq::socket_type::sub) {
    sock_.set(zmq::sockopt::linger, 0);
    sock_.set(zmq::sockopt::rcvhwm, rcvhwm);
    for (const auto& t : topics) sock_.set(zmq::sockopt::subscribe, t);
    sock_.connect(endpoint);
    thread_ = std::thread([this] { run(); });
  }
  ~Subscriber() { stop(); }

  void stop() {
    stop_ = true;
    if (thread_.joinable()) thread_.join();
  }

  std::vector<Received> messages() const {
    std::lock_guard lock(mu_);
    return msgs_;
  }
  size_t count(const std::string& topic) const {
    std::lock_guard lock(mu_);
    size_t n = 0;
    for (const auto& m : msgs_) n += m.topic == topic;
    return n;
  }
  template <typename M>
  std::vector<M> decoded(const std::string& topic) const {
    std::vector<M> out;
    for (const auto& m : messages()) {
      if (m.topic != topic) continue;
      M x;
      REQUIRE(x.ParseFromString(m.payload));
      out.push_back(std::move(x));
    }
    return out;
  }
  // Waits until `pred(messages)` or the timeout; returns pred's last value.
  bool wait_for(const std::function<bool(const std::vector<Received>&)>& pred, double timeout_s) const {
    const auto until = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
    while (std::chrono::steady_clock::now() < until) {
      if (pred(messages())) return true;
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    return pred(messages());
  }

 private:
  void run() {
    zmq::pollitem_t items[] = {{sock_.handle(), 0, ZMQ_POLLIN, 0}};
    while (!stop_) {
      zmq::poll(items, 1, std::chrono::milliseconds(20));
      if (!(items[0].revents & ZMQ_POLLIN)) continue;
      while (true) {
        zmq::message_t t, p;
        if (!sock_.recv(t, zmq::recv_flags::dontwait)) break;
        if (t.more()) (void)sock_.recv(p, zmq::recv_flags::none);
        std::lock_guard lock(mu_);
        msgs_.push_back({t.to_string(), p.to_string(), std::chrono::steady_clock::now()});
      }
    }
  }

  zmq::socket_t sock_;
  std::thread thread_;
  std::atomic<bool> stop_{false};
  mutable std::mutex mu_;
  std::vector<Received> msgs_;
};

// A REQ client with a receive timeout; a lost reply makes it reopen (lazy pirate).
class ControlClient {
 public:
  ControlClient(zmq::context_t& ctx, std::string endpoint) : ctx_(ctx), endpoint_(std::move(endpoint)) { open(); }

  std::optional<v1::Reply> request(const v1::Request& r, int timeout_ms = 3000) {
    return send_frames({r.SerializeAsString()}, timeout_ms);
  }
  // Raw frames (garbage, several parts); the reply if one came and parsed.
  std::optional<v1::Reply> send_frames(const std::vector<std::string>& frames, int timeout_ms = 3000) {
    for (size_t i = 0; i < frames.size(); ++i) {
      sock_->send(zmq::buffer(frames[i]), i + 1 < frames.size() ? zmq::send_flags::sndmore : zmq::send_flags::none);
    }
    zmq::pollitem_t items[] = {{sock_->handle(), 0, ZMQ_POLLIN, 0}};
    zmq::poll(items, 1, std::chrono::milliseconds(timeout_ms));
    if (!(items[0].revents & ZMQ_POLLIN)) {
      open();
      return std::nullopt;
    }
    zmq::message_t m;
    (void)sock_->recv(m);
    v1::Reply rep;
    if (!rep.ParseFromArray(m.data(), static_cast<int>(m.size()))) return std::nullopt;
    return rep;
  }

 private:
  void open() {
    sock_ = std::make_unique<zmq::socket_t>(ctx_, zmq::socket_type::req);
    sock_->set(zmq::sockopt::linger, 0);
    sock_->connect(endpoint_);
  }
  zmq::context_t& ctx_;
  std::string endpoint_;
  std::unique_ptr<zmq::socket_t> sock_;
};

inline v1::Request status_request(uint64_t id = 1) {
  v1::Request r;
  r.set_id(id);
  r.mutable_status();
  return r;
}

inline uint64_t error_count(const v1::Status& s, const std::string& kind) {
  for (const auto& e : s.errors()) {
    if (e.kind() == kind) return e.count();
  }
  FAIL("Status.errors has no " << kind);
  return 0;
}

// A Runtime run on its own thread (Runtime::run blocks), built on the calling thread so
// construction errors surface in the test.
class DaemonThread {
 public:
  explicit DaemonThread(runtime::RuntimeOptions opt, std::optional<double> for_s = std::nullopt)
      : rt_(std::make_unique<runtime::Runtime>(std::move(opt))) {
    thread_ = std::thread([this, for_s] {
      result_ = rt_->run(for_s);
      done_ = true;
    });
  }
  static runtime::RuntimeOptions options(const std::string& yaml, bool live_clock = true) {
    runtime::RuntimeOptions o;
    o.config = daemon::parse_daemon_config(yaml, "<test>");
    o.live_clock = live_clock;
    runtime::set_log_level(o.config.log_level);
    return o;
  }
  ~DaemonThread() { stop("test end"); }

  runtime::Runtime& rt() { return *rt_; }
  std::string pub() const { return rt_->pub_endpoint(); }
  std::string ctl() const { return rt_->control_endpoint(); }
  bool done() const { return done_.load(); }
  // Waits for the run to end by itself (end of stream, --for-s) at most `timeout_s`; false if not.
  bool wait_done(double timeout_s) {
    const auto until = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
    while (!done_ && std::chrono::steady_clock::now() < until)
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    if (done_ && thread_.joinable()) thread_.join();
    return done_;
  }
  runtime::RunResult stop(const std::string& why) {
    if (rt_) rt_->request_stop(why);
    if (thread_.joinable()) thread_.join();
    return result_;
  }
  const runtime::RunResult& result() const { return result_; }

 private:
  std::unique_ptr<runtime::Runtime> rt_;
  std::thread thread_;
  std::atomic<bool> done_{false};
  runtime::RunResult result_;
};

// A child process with stdout/stderr to files; killed (SIGKILL) by the destructor if still alive.
class Child {
 public:
  Child(const std::vector<std::string>& argv, const std::string& stdout_path, const std::string& stderr_path) {
    std::vector<char*> args;
    for (const auto& a : argv) args.push_back(const_cast<char*>(a.c_str()));
    args.push_back(nullptr);
    posix_spawn_file_actions_t fa;
    posix_spawn_file_actions_init(&fa);
    posix_spawn_file_actions_addopen(&fa, 1, stdout_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    posix_spawn_file_actions_addopen(&fa, 2, stderr_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    // The stop signals at their default action and unblocked, as from an interactive shell: the tests send
    // them, and a daemon keeps a signal that is ignored at its start ignored (a runner under nohup ignores SIGHUP).
    posix_spawnattr_t attr;
    posix_spawnattr_init(&attr);
    sigset_t stop_signals, none;
    sigemptyset(&stop_signals);
    for (const int sig : {SIGINT, SIGTERM, SIGHUP}) sigaddset(&stop_signals, sig);
    sigemptyset(&none);
    posix_spawnattr_setsigdefault(&attr, &stop_signals);
    posix_spawnattr_setsigmask(&attr, &none);
    posix_spawnattr_setflags(&attr, POSIX_SPAWN_SETSIGDEF | POSIX_SPAWN_SETSIGMASK);
    const int rc = posix_spawn(&pid_, args[0], &fa, &attr, args.data(), environ);
    posix_spawnattr_destroy(&attr);
    posix_spawn_file_actions_destroy(&fa);
    REQUIRE(rc == 0);
  }
  ~Child() {
    if (pid_ > 0 && !exited_) {
      kill(pid_, SIGKILL);
      int st = 0;
      waitpid(pid_, &st, 0);
    }
  }
  void signal(int sig) { kill(pid_, sig); }
  // The exit status, or nullopt if still running after `timeout_s`. -signal when killed by one.
  std::optional<int> wait(double timeout_s) {
    const auto until = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
    while (true) {
      int st = 0;
      const pid_t r = waitpid(pid_, &st, WNOHANG);
      if (r == pid_) {
        exited_ = true;
        return WIFEXITED(st) ? WEXITSTATUS(st) : -WTERMSIG(st);
      }
      if (std::chrono::steady_clock::now() >= until) return std::nullopt;
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
  }

 private:
  pid_t pid_ = -1;
  bool exited_ = false;
};

}  // namespace ego4o::test
