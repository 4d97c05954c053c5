// `ego4o record`: serve with a recording of every raw input from the first sample (docs/RECORDING.md).
#include <memory>
#include <optional>
#include <string>

#include "daemon/commands.h"
#include "daemon/daemon_config.h"
#include "daemon/runtime/daemon_run.h"
#include "daemon/runtime/estimators.h"

namespace ego4o::daemon {

namespace {

struct RecordArgs {
  std::string config;
  std::string out;
  double for_s = 0.0;
  std::string pub;
  std::string control;
};

}  // namespace

void add_record_command(CLI::App& app, int& rc) {
  auto* cmd = app.add_subcommand("record", "Run the daemon and record its raw inputs (replayable with `ego4o replay`)");
  auto a = std::make_shared<RecordArgs>();
  cmd->add_option("--config", a->config, "Daemon configuration")->required()->check(CLI::ExistingFile);
  cmd->add_option("--out", a->out, "The recording to write (.e4rec)")->required();
  cmd->add_option("--for-s", a->for_s,
                  "Stop after this many seconds (0: until SIGINT/SIGTERM, control shutdown or end of the sources)")
      ->check(CLI::Range(0.0, 1e7));  // 1e7 s is 115 days; beyond it the ns arithmetic would overflow
  cmd->add_option("--pub", a->pub, "Override publish.pub_endpoint");
  cmd->add_option("--control", a->control, "Override publish.control_endpoint");
  cmd->callback([a, &rc] {
    runtime::log_to_stderr();
    runtime::RuntimeOptions opt;
    opt.config = load_daemon_config(a->config);
    opt.config.record.path = a->out;  // opened before any source starts: the file covers the whole run
    if (!a->pub.empty()) opt.config.publish.pub_endpoint = a->pub;
    if (!a->control.empty()) opt.config.publish.control_endpoint = a->control;
    opt.estimators = daemon_estimators();
    rc = runtime::run_daemon(std::move(opt), a->for_s > 0 ? std::optional<double>(a->for_s) : std::nullopt);
  });
}

}  // namespace ego4o::daemon
