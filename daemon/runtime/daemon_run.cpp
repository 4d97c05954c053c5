// run_daemon: SignalWaiter, Runtime, exit status.
#include "daemon/runtime/daemon_run.h"

#include <google/protobuf/stubs/logging.h>
#include <spdlog/sinks/stdout_color_sinks.h>
#include <spdlog/spdlog.h>

namespace ego4o::runtime {

void set_log_level(const std::string& level) { spdlog::set_level(spdlog::level::from_str(level)); }

void log_to_stderr() {
  spdlog::set_default_logger(
      std::make_shared<spdlog::logger>("ego4o", std::make_shared<spdlog::sinks::stderr_color_sink_mt>()));
}

namespace {

// libprotobuf logs every invalid UTF-8 string it refuses to parse at ERROR on stderr: a peer
// sending garbage to the control socket could flood the log. The control dispatcher already
// counts and answers those; protobuf's own messages go to debug.
void protobuf_log(google::protobuf::LogLevel level, const char* file, int line, const std::string& message) {
  if (level >= google::protobuf::LOGLEVEL_FATAL) {
    spdlog::critical("protobuf {}:{}: {}", file, line, message);
  } else {
    spdlog::debug("protobuf {}:{}: {}", file, line, message);
  }
}

}  // namespace

int run_daemon(RuntimeOptions opt, std::optional<double> for_s) {
  SignalWaiter signals;  // first: the runtime's threads inherit the blocked mask
  log_to_stderr();
  set_log_level(opt.config.log_level);
  google::protobuf::SetLogHandler(&protobuf_log);
  std::unique_ptr<Runtime> rt;
  try {
    rt = std::make_unique<Runtime>(std::move(opt));
  } catch (const std::exception& e) {
    spdlog::error("{}", e.what());
    return 1;
  }
  const RunResult r = rt->run(for_s, &signals);
  rt.reset();
  if (r.exit_code != 0) spdlog::error("stopped after a failure ({})", r.reason);
  return r.exit_code;
}

}  // namespace ego4o::runtime
