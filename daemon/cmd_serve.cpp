// `ego4o serve`: the capture daemon (docs/DAEMON.md), and the table of pose estimators this executable offers.
#include <memory>
#include <optional>
#include <stdexcept>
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

void RunOverrides::add_to(CLI::App& cmd, const std::string& for_s_help) {
  cmd.add_option("--for-s", for_s, for_s_help)
      ->check(CLI::Range(0.0, 1e7));  // 1e7 s is 115 days; beyond it the ns arithmetic would overflow
  cmd.add_option("--pub", pub, "Override publish.pub_endpoint");
  cmd.add_option("--control", control, "Override publish.control_endpoint");
  cmd.add_option("--log-level", log_level, "Override log_level")->check(CLI::IsMember(kLogLevels));
}

void RunOverrides::apply(DaemonConfig& config) const {
  if (!pub.empty()) config.publish.pub_endpoint = pub;
  if (!control.empty()) config.publish.control_endpoint = control;
  // The overrides skip the config's validation, so they get its endpoint checks here.
  if (const auto e = publish_endpoints_problem(config.publish)) {
    const bool overridden = e->key == "pub_endpoint" ? !pub.empty() : !control.empty();
    const std::string flag = e->key == "pub_endpoint" ? "--pub" : "--control";
    throw std::invalid_argument((overridden ? flag : "publish." + e->key) + " " + e->what);
  }
  if (!log_level.empty()) config.log_level = log_level;
}

namespace {

struct ServeArgs {
  std::string config;
  std::string record;
  RunOverrides run;
};

}  // namespace

void add_serve_command(CLI::App& app, int& rc) {
  auto* cmd =
      app.add_subcommand("serve", "Run the capture daemon: drivers -> pipeline -> model -> ZeroMQ (docs/DAEMON.md)");
  auto a = std::make_shared<ServeArgs>();
  cmd->add_option("--config", a->config, "Daemon configuration (configs/default.yaml documents every key)")
      ->required()
      ->check(CLI::ExistingFile);
  cmd->add_option("--record", a->record, "Record every raw input from the start into this file (record.path)");
  a->run.add_to(*cmd, "Stop after this many seconds (0: until SIGINT/SIGTERM or control shutdown)");
  cmd->callback([a, &rc] {
    runtime::log_to_stderr();
    runtime::RuntimeOptions opt;
    opt.config = load_daemon_config(a->config);
    if (!a->record.empty()) opt.config.record.path = a->record;
    a->run.apply(opt.config);
    opt.estimators = daemon_estimators();
    rc = runtime::run_daemon(std::move(opt), a->run.duration_s());
  });
}

}  // namespace ego4o::daemon
