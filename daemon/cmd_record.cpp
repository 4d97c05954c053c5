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
  RunOverrides run;
};

}  // namespace

void add_record_command(CLI::App& app, int& rc) {
  auto* cmd = app.add_subcommand("record", "Run the daemon and record its raw inputs (replayable with `ego4o replay`)");
  auto a = std::make_shared<RecordArgs>();
  cmd->add_option("--config", a->config, "Daemon configuration")->required()->check(CLI::ExistingFile);
  cmd->add_option("--out", a->out, "The recording to write (.e4rec)")->required();
  a->run.add_to(*cmd, "Stop after this many seconds (0: until SIGINT/SIGTERM, control shutdown or end of the sources)");
  cmd->callback([a, &rc] {
    runtime::log_to_stderr();
    runtime::RuntimeOptions opt;
    opt.config = load_daemon_config(a->config);
    opt.config.record.path = a->out;  // opened before any source starts: the file covers the whole run
    a->run.apply(opt.config);
    opt.estimators = daemon_estimators();
    rc = runtime::run_daemon(std::move(opt), a->run.duration_s());
  });
}

}  // namespace ego4o::daemon
