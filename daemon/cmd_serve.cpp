// `ego4o serve`: the capture daemon (docs/DAEMON.md), and the table of pose estimators this executable offers.
#include <memory>
#include <optional>
#include <string>

#include "daemon/capture_estimator.h"
#include "daemon/commands.h"
#include "daemon/daemon_config.h"
#include "daemon/runtime/daemon_run.h"
#include "daemon/runtime/estimators.h"

namespace ego4o::daemon {

runtime::EstimatorTable daemon_estimators() {
  runtime::EstimatorTable t = runtime::builtin_estimators();
  // libtorch estimators: a factory `std::unique_ptr<stream::PoseEstimator>(const stream::EstimatorSpec&)` each.
  t.add("capture", &make_capture_estimator, "the trained capture model in model.dir (libtorch)");
  return t;
}

namespace {

struct ServeArgs {
  std::string config;
  double for_s = 0.0;
  std::string record;
  std::string pub;
  std::string control;
  std::string log_level;
};

}  // namespace

void add_serve_command(CLI::App& app, int& rc) {
  auto* cmd =
      app.add_subcommand("serve", "Run the capture daemon: drivers -> pipeline -> model -> ZeroMQ (docs/DAEMON.md)");
  auto a = std::make_shared<ServeArgs>();
  cmd->add_option("--config", a->config, "Daemon configuration (configs/default.yaml documents every key)")
      ->required()
      ->check(CLI::ExistingFile);
  cmd->add_option("--for-s", a->for_s, "Stop after this many seconds (0: until SIGINT/SIGTERM or control shutdown)")
      ->check(CLI::Range(0.0, 1e7));  // 1e7 s is 115 days; beyond it the ns arithmetic would overflow
  cmd->add_option("--record", a->record, "Record every raw input from the start into this file (record.path)");
  cmd->add_option("--pub", a->pub, "Override publish.pub_endpoint");
  cmd->add_option("--control", a->control, "Override publish.control_endpoint");
  cmd->add_option("--log-level", a->log_level, "Override log_level")->check(CLI::IsMember(kLogLevels));
  cmd->callback([a, &rc] {
    runtime::log_to_stderr();
    runtime::RuntimeOptions opt;
    opt.config = load_daemon_config(a->config);
    if (!a->record.empty()) opt.config.record.path = a->record;
    if (!a->pub.empty()) opt.config.publish.pub_endpoint = a->pub;
    if (!a->control.empty()) opt.config.publish.control_endpoint = a->control;
    if (!a->log_level.empty()) opt.config.log_level = a->log_level;
    opt.estimators = daemon_estimators();
    rc = runtime::run_daemon(std::move(opt), a->for_s > 0 ? std::optional<double>(a->for_s) : std::nullopt);
  });
}

}  // namespace ego4o::daemon
