// Subcommands of the ego4o executable; each adds itself to the CLI11 app (the only command-line parser).
#pragma once

#include <CLI/CLI.hpp>

namespace ego4o::daemon {

void add_doctor_command(CLI::App& app);

}  // namespace ego4o::daemon
