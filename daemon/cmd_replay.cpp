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
  double for_s = 0.0;
  bool loop = false;
  bool salvage = false;
  std::string record;
  std::string pub;
  std::string control;
};

// The configuration the recording was made with (its first config record), if any.
std::optional<std::string> recorded_config(const std::string& path, bool salvage) {
  replay::RecordingReader reader(path, replay::ReaderOptions{salvage});  // throws RecordingError naming the file
  for (int i = 0; i < 64; ++i) {  // the daemon writes it first; do not scan a whole file
    auto r = reader.next();
    if (!r) break;
    if (const auto* t = std::get_if<replay::TextRecord>(&*r); t && t->type == replay::RecordType::kConfig)
      return t->text;
  }
  return std::nullopt;
}

}  // namespace

void add_replay_command(CLI::App& app, int& rc) {
  auto* cmd = app.add_subcommand("replay", "Replay a recording through the pipeline and publish like `serve`");
  auto a = std::make_shared<ReplayArgs>();
  cmd->add_option("file", a->file, "The recording (.e4rec)")->required()->check(CLI::ExistingFile);
  cmd->add_option("--speed", a->speed, "1 real time, 4 four times faster, 0 as fast as possible")
      ->check(CLI::NonNegativeNumber);
  cmd->add_option("--config", a->config,
                  "Daemon configuration to use instead of the recorded one (its drivers are replaced by the replay)")
      ->check(CLI::ExistingFile);
  cmd->add_option("--for-s", a->for_s, "Stop after this many seconds (0: at the end of the recording)")
      ->check(CLI::Range(0.0, 1e7));  // 1e7 s is 115 days; beyond it the ns arithmetic would overflow
  cmd->add_flag("--loop", a->loop, "Start again at the end (until stopped)");
  cmd->add_flag("--salvage", a->salvage,
                "Skip damaged chunks (and a damaged file header) instead of stopping at the first one");
  cmd->add_option("--record", a->record, "Record the replayed inputs again into this file");
  cmd->add_option("--pub", a->pub, "Override publish.pub_endpoint");
  cmd->add_option("--control", a->control, "Override publish.control_endpoint");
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
    runtime::RuntimeOptions opt;
    if (!a->config.empty()) {
      opt.config = load_daemon_config(a->config);
    } else if (auto text = recorded_config(a->file, a->salvage)) {
      opt.config = parse_daemon_config(*text, a->file + " (recorded config)");
    } else {
      spdlog::warn("{} holds no config record; using the defaults", a->file);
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
    if (!a->pub.empty()) opt.config.publish.pub_endpoint = a->pub;
    if (!a->control.empty()) opt.config.publish.control_endpoint = a->control;
    opt.estimators = daemon_estimators();
    rc = runtime::run_daemon(std::move(opt), a->for_s > 0 ? std::optional<double>(a->for_s) : std::nullopt);
  });
}

}  // namespace ego4o::daemon
