// ego4o: the capture daemon and its tools, one executable with subcommands.
#include <spdlog/spdlog.h>

#include <CLI/CLI.hpp>
#include <exception>

#include "daemon/commands.h"
#include "daemon/version.h"

int main(int argc, char** argv) {
  CLI::App app{"ego4o: live full-body motion capture from sparse wearable IMUs"};
  app.set_version_flag("--version", std::string("ego4o ") + ego4o::kVersion);
  app.require_subcommand(1);
  int rc = 0;
  ego4o::daemon::add_doctor_command(app, rc);
  ego4o::daemon::add_dataset_command(app, rc);
  ego4o::daemon::add_train_command(app, rc);
  ego4o::daemon::add_eval_command(app, rc);
  ego4o::daemon::add_serve_command(app, rc);
  ego4o::daemon::add_tap_command(app, rc);
  ego4o::daemon::add_record_command(app, rc);
  ego4o::daemon::add_replay_command(app, rc);
  ego4o::daemon::add_bench_command(app, rc);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  } catch (const std::exception& e) {
    spdlog::error("{}", e.what());
    return 1;
  }
  return rc;
}
