// `ego4o replay`: a recording fed back through the same pipeline by the `replay` driver, published like serve.
#include <spdlog/spdlog.h>

#include <filesystem>
#include <memory>
#include <optional>
#include <string>

#include "daemon/commands.h"
#include "daemon/daemon_config.h"
#include "daemon/runtime/daemon_run.h"
#include "daemon/runtime/estimators.h"
#include "drivers/replay/recording.h"

namespace ego4o::daemon {

namespace {

struct ReplayArgs {
  std::string file;
  double speed = 1.0;
  std::string config;
  bool loop = false;
  bool salvage = false;
  std::string record;
  RunOverrides run;
};

struct Probe {
  bool any_record = false;
  std::optional<std::string> config;  // the configuration it was made with (its first config record)
  std::string stop_reason;            // why the read ended, if it was not clean
};

// The first records of a recording, read before the replay starts.
Probe probe(const std::string& path, bool salvage) {
  replay::RecordingReader reader(path, replay::ReaderOptions{salvage});  // throws RecordingError naming the file
  Probe p;
  for (int i = 0; i < 64; ++i) {  // the daemon writes the config first; do not scan a whole file
    auto r = reader.next();
    if (!r) break;
    p.any_record = true;
    if (const auto* t = std::get_if<replay::TextRecord>(&*r); t && t->type == replay::RecordType::kConfig) {
      p.config = t->text;
      break;
    }
  }
  p.stop_reason = reader.report().stop_reason;
  return p;
}

}  // namespace

void add_replay_command(CLI::App& app, int& rc) {
  auto* cmd = app.add_subcommand("replay", "Replay a recording through the pipeline and publish like `serve`");
  auto a = std::make_shared<ReplayArgs>();
  cmd->add_option("file", a->file, "The recording (.e4rec)")->required()->check(CLI::ExistingFile);
  cmd->add_option("--speed", a->speed, "1 real time, 4 four times faster, 0 as fast as possible")
      ->check(CLI::Range(0.0, 1e6));  // a bound CLI11 prints readably (NonNegativeNumber prints DBL_MAX)
  cmd->add_option("--config", a->config,
                  "Daemon configuration to use instead of the recorded one (its drivers are replaced by the replay)")
      ->check(CLI::ExistingFile);
  cmd->add_flag("--loop", a->loop, "Start again at the end (until stopped)");
  cmd->add_flag("--salvage", a->salvage,
                "Skip damaged chunks (and a damaged file header) instead of stopping at the first one");
  cmd->add_option("--record", a->record, "Record the replayed inputs again into this file");
  a->run.add_to(*cmd, "Stop after this many seconds (0: at the end of the recording)");
  cmd->callback([a, &rc] {
    runtime::log_to_stderr();
    std::error_code ec;
    if (!a->record.empty() && std::filesystem::exists(a->record, ec)) {
      const bool self = std::filesystem::equivalent(a->record, a->file, ec);
      spdlog::error("--record {}: already exists{}; recordings are never overwritten", a->record,
                    self ? " (it is the recording being replayed)" : "");
      rc = 1;
      return;
    }
    const Probe first = probe(a->file, a->salvage);
    if (!first.any_record) {
      // A header alone, or a first chunk cut short: a replay would publish nothing and end "cleanly".
      spdlog::error("{}: no intact record to replay ({}){}", a->file,
                    first.stop_reason.empty() ? "the file ends after its header" : first.stop_reason,
                    a->salvage ? "" : "; --salvage reads past damaged chunks");
      rc = 1;
      return;
    }
    runtime::RuntimeOptions opt;
    if (!a->config.empty()) {
      opt.config = load_daemon_config(a->config);
    } else if (first.config) {
      opt.config = parse_daemon_config(*first.config, a->file + " (recorded config)");
    } else {
      spdlog::warn(
          "{} holds no config record (its first chunk is lost?): replaying with the default configuration, whose "
          "estimator is the model-free kinematic one; give --config for the recorded model",
          a->file);
      opt.config = parse_daemon_config("{}", "<defaults>");
    }
    DriverEntry e;
    e.driver = "replay";
    e.options = YAML::Node(YAML::NodeType::Map);
    e.options["path"] = a->file;
    e.options["speed"] = a->speed;
    e.options["loop"] = a->loop;
    e.options["skip_corrupt_chunks"] = a->salvage;
    e.line = 0;
    opt.config.imu = {e};
    opt.config.camera.clear();               // the replay re-emits the recorded camera metadata itself
    opt.config.stream.deterministic = true;  // frames follow the recorded order only (docs/DAEMON.md)
    opt.config.record.path = a->record;
    a->run.apply(opt.config);
    opt.estimators = daemon_estimators();
    rc = runtime::run_daemon(std::move(opt), a->run.duration_s());
  });
}

}  // namespace ego4o::daemon
