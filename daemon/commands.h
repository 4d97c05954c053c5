// Subcommands of the ego4o executable; each adds itself to the CLI11 app (the only command-line parser).
#pragma once

#include <CLI/CLI.hpp>

namespace ego4o::runtime {
class EstimatorTable;
}

namespace ego4o::daemon {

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
// Benchmarks: `ego4o bench stream` (docs/PERFORMANCE.md).
void add_bench_command(CLI::App& app, int& rc);

// The pose estimators the daemon offers (model.kind), an explicit table (daemon/cmd_serve.cpp):
// the runtime's model-free ones plus the libtorch ones this executable links.
runtime::EstimatorTable daemon_estimators();

}  // namespace ego4o::daemon
