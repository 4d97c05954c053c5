// Subcommands of the ego4o executable; each adds itself to the CLI11 app (the only command-line parser).
#pragma once

#include <CLI/CLI.hpp>
#include <optional>
#include <string>

namespace ego4o::runtime {
class EstimatorTable;
}

namespace ego4o::daemon {

struct DaemonConfig;

// Each command stores its exit status in `rc` when it runs.
void add_doctor_command(CLI::App& app, int& rc);
void add_dataset_command(CLI::App& app, int& rc);
void add_train_command(CLI::App& app, int& rc);
void add_eval_command(CLI::App& app, int& rc);
// The capture daemon (docs/DAEMON.md): serve, tap, record, replay.
void add_serve_command(CLI::App& app, int& rc);
void add_tap_command(CLI::App& app, int& rc);
void add_record_command(CLI::App& app, int& rc);
void add_replay_command(CLI::App& app, int& rc);
void add_control_command(CLI::App& app, int& rc);  // one control-socket command from the shell
// Benchmarks: `ego4o bench stream` (docs/PERFORMANCE.md).
void add_bench_command(CLI::App& app, int& rc);

// What serve, record and replay share on their command lines: how long to run and overrides of the
// configuration's endpoints and log level (daemon/cmd_serve.cpp).
struct RunOverrides {
  double for_s = 0.0;  // 0: until stopped (or the sources end)
  std::string pub, control, log_level;

  void add_to(CLI::App& cmd, const std::string& for_s_help);
  void apply(DaemonConfig& config) const;
  std::optional<double> duration_s() const { return for_s > 0 ? std::optional<double>(for_s) : std::nullopt; }
};

// The pose estimators the daemon offers (model.kind), an explicit table (daemon/cmd_serve.cpp):
// the runtime's model-free ones plus the libtorch ones this executable links.
runtime::EstimatorTable daemon_estimators();

}  // namespace ego4o::daemon
