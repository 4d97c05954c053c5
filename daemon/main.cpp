// ego4o: the capture daemon and its tools, one executable with subcommands.
#include <CLI/CLI.hpp>
#include <exception>
#include <iostream>
#include <optional>
#include <string>

#include "daemon/commands.h"
#include "daemon/version.h"

namespace {

// CLI11 answers a mistyped command ("ego4o sreve", "ego4o dataset biuld") with "A subcommand is required":
// name the word it did not know instead.
std::optional<std::string> unknown_command(CLI::App& app, int argc, char** argv) {
  CLI::App* level = &app;
  std::string path = "ego4o";
  for (int i = 1; i < argc; ++i) {
    const std::string word = argv[i];
    if (word.empty() || word.front() == '-') return std::nullopt;
    const auto subs = level->get_subcommands([](CLI::App*) { return true; });
    if (subs.empty()) return std::nullopt;  // a positional argument of a command
    CLI::App* next = nullptr;
    for (CLI::App* s : subs) {
      if (s->check_name(word)) next = s;
    }
    if (!next) return "unknown command '" + word + "' (" + path + " --help lists them)";
    level = next;
    path += " " + word;
  }
  return std::nullopt;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"ego4o: live full-body motion capture from sparse wearable IMUs"};
  app.set_version_flag("--version", std::string("ego4o ") + ego4o::kVersion);
  app.require_subcommand(1);
  app.option_defaults()->always_capture_default();  // --help shows every default (inherited by subcommands)
  int rc = 0;
  ego4o::daemon::add_doctor_command(app, rc);
  ego4o::daemon::add_dataset_command(app, rc);
  ego4o::daemon::add_train_command(app, rc);
  ego4o::daemon::add_eval_command(app, rc);
  ego4o::daemon::add_serve_command(app, rc);
  ego4o::daemon::add_tap_command(app, rc);
  ego4o::daemon::add_record_command(app, rc);
  ego4o::daemon::add_replay_command(app, rc);
  ego4o::daemon::add_control_command(app, rc);
  ego4o::daemon::add_bench_command(app, rc);
  if (const auto unknown = unknown_command(app, argc, argv)) {
    std::cerr << "ego4o: " << *unknown << "\n";
    return 2;
  }
  try {
    app.parse(argc, argv);
  } catch (const CLI::RequiredError& e) {
    // CLI11 checks required options before unexpected ones, so `serve --confg FILE` would say "--config is
    // required": the misspelling is the better answer.
    const auto extras = app.remaining(true);
    if (extras.empty()) return app.exit(e) == 0 ? 0 : 2;
    std::string list;
    for (const auto& x : extras) list += " " + x;
    std::cerr << "ego4o: unexpected arguments:" << list << " (the command's --help lists its options)\n";
    return 2;
  } catch (const CLI::ParseError& e) {
    // --help and --version exit 0; every usage error exits 2 (CLI11's own codes, 105-109, mean nothing to a
    // shell script), after CLI11's message.
    return app.exit(e) == 0 ? 0 : 2;
  } catch (const std::exception& e) {
    // On stderr whatever the command's logger: a script reading stdout (tap --json, eval) must not get it.
    std::cerr << "ego4o: error: " << e.what() << "\n";
    return 1;
  }
  return rc;
}
