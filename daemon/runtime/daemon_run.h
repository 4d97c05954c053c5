// One call that runs a daemon to its end for the serve/record/replay commands: signals, logging, exit status.
#pragma once

#include <optional>

#include "daemon/runtime/runtime.h"

namespace ego4o::runtime {

// Blocks SIGINT/SIGTERM first (before any thread exists), sets the log level from the config,
// builds the Runtime and runs it until a stop (Runtime::run). Returns the exit status: 0 after a
// clean stop (signal, control shutdown, --for-s, end of every source), 1 when building failed
// (the error is logged, naming file:line:key or the endpoint) or a runtime thread failed.
int run_daemon(RuntimeOptions opt, std::optional<double> for_s);

// Logs to stderr from now on (spdlog's default logger): stdout stays free for data. The daemon
// commands call it first, so that config errors go there too.
void log_to_stderr();

// Applies `log_level` (trace ... off) to spdlog's default logger.
void set_log_level(const std::string& level);

}  // namespace ego4o::runtime
