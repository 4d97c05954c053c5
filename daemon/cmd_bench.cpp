// `ego4o bench stream`: the streaming path's compute per frame (incremental vs naive full-window recomputation,
// in the same run) and the publish latency of a live in-process daemon on the simulated wearer.
#include <torch/torch.h>

#include <spdlog/spdlog.h>

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <random>
#include <string>
#include <thread>
#include <vector>
#include <zmq.hpp>

#include "daemon/capture_estimator.h"
#include "daemon/commands.h"
#include "daemon/daemon_config.h"
#include "daemon/runtime/daemon_run.h"
#include "daemon/runtime/latency.h"
#include "daemon/runtime/runtime.h"
#include "pipeline/capture/capture_model.h"
#include "pipeline/core/clock.h"
#include "pipeline/core/rotation.h"
#include "pipeline/model/threads.h"
#include "pipeline/model/vqvae.h"
#include "pipeline/model/vqvae_io.h"
#include "pipeline/stream/tokenizer.h"
#include "proto/ego4o.pb.h"
#include "proto/topics.h"

namespace ego4o::daemon {

namespace {

namespace fs = std::filesystem;

struct BenchArgs {
  std::string preset = "cpu";
  std::string model;
  int threads = 1;  // 1 measured faster than 2 for both presets on this 2-core machine (docs/PERFORMANCE.md)
  int steps = 150;
  double live_s = 12.0;
  std::string json;  // empty with json_flag, or "-": stdout
  bool json_flag = false;
  bool json_to_stdout() const { return json_flag && (json.empty() || json == "-"); }
};

// Nearest-rank percentiles as the daemon's status reports them (runtime::summarize_latency), and the mean.
struct Timing {
  runtime::LatencySummary pct;
  double mean_ms = 0;
};

Timing timing(const std::vector<int64_t>& values_ns) {
  Timing t;
  t.pct = runtime::summarize_latency(values_ns, values_ns.size());
  double sum = 0;
  for (int64_t v : values_ns) sum += static_cast<double>(v);
  if (!values_ns.empty()) t.mean_ms = sum * 1e-6 / static_cast<double>(values_ns.size());
  return t;
}

double peak_rss_mb() {
  std::ifstream in("/proc/self/status");
  for (std::string line; std::getline(in, line);) {
    if (line.rfind("VmHWM:", 0) == 0) return std::stod(line.substr(6)) / 1024.0;  // kB
  }
  return 0.0;
}

// The model to time: --model, else models/default for the cpu preset when it exists, else untrained
// weights of the preset's configs (the timing does not depend on the weights; the output says which).
struct BenchModel {
  std::string dir;  // a model directory the daemon can load
  std::string weights;
  fs::path temp;  // removed at the end when we wrote it
};

BenchModel prepare_model(const BenchArgs& a) {
  BenchModel m;
  if (!a.model.empty()) {
    m.dir = a.model;
    m.weights = "trained (" + a.model + ")";
    return m;
  }
  // Relative to the working directory (the repository root, as the Makefile runs it), else the source tree.
  const fs::path root = fs::exists("configs/model") ? fs::path(".") : fs::path(EGO4O_SOURCE_DIR);
  if (a.preset == "cpu" && fs::exists(root / "models/default/model.json")) {
    m.dir = (root / "models/default").string();
    m.weights = "trained (models/default)";
    return m;
  }
  const auto vq_cfg = model::load_vqvae_config((root / ("configs/model/vqvae-" + a.preset + ".yaml")).string());
  const auto enc_cfg = capture::load_encoder_config((root / ("configs/model/encoder-" + a.preset + ".yaml")).string());
  torch::manual_seed(0);
  model::LoadedVqvae vq;
  vq.config = vq_cfg;
  vq.model = model::make_vqvae(vq_cfg);
  {
    torch::NoGradGuard ng;  // codebooks are zeros until training initialises them: give every code its own vector
    for (int p = 0; p < vq.model->num_parts(); ++p) vq.model->codebook(p).normal_();
  }
  vq.model->eval();
  vq.mean = torch::zeros({263});
  vq.std = torch::ones({263}) * 0.1;
  capture::MultiModalEncoder enc(enc_cfg, vq_cfg.codebook_size);
  m.temp = fs::temp_directory_path() / ("ego4o-bench-" + std::to_string(::getpid()));
  capture::save_encoder_model(m.temp.string(), *enc, vq, {{"note", "untrained weights for ego4o bench stream"}});
  m.dir = m.temp.string();
  m.weights = "untrained (" + a.preset + " preset sizes; timing only)";
  return m;
}

// Token steps of a moving wearer with all five sensors: small accelerations, orientations turning slowly.
std::vector<stream::TokenStep> synthetic_steps(int n) {
  std::mt19937 rng(7);
  std::normal_distribution<float> acc(0.0f, 0.1f);  // acc / 30, the token's scale
  std::vector<stream::TokenStep> out(static_cast<size_t>(n));
  for (int s = 0; s < n; ++s) {
    auto& st = out[static_cast<size_t>(s)];
    st.step = s;
    st.present = core::kAllImus;
    for (int loc = 0; loc < core::kNumImuLocations; ++loc) {
      for (int k = 0; k < 4; ++k) {
        const double t = (4.0 * s + k) / 30.0;
        const core::Mat3 R = core::rot_y(0.3 * std::sin(0.5 * t + loc)) * core::rot_x(0.4 * std::sin(2.0 * t + loc));
        const auto six = core::to_6d_rows(R);
        float* v = st.values.data() + (loc + 1) * stream::kTokenValues + k * stream::kValuesPerFrame;
        for (int i = 0; i < 3; ++i) v[i] = acc(rng);
        for (int i = 0; i < 6; ++i) v[3 + i] = static_cast<float>(six[i]);
      }
    }
  }
  return out;
}

nlohmann::json compute_bench(const BenchModel& bm, const BenchArgs& a, std::string& table) {
  auto model = capture::load_capture_model(bm.dir);
  stream::EstimatorSpec spec;
  spec.kind = "capture";
  spec.model_dir = bm.dir;
  spec.threads = a.threads;
  spec.incremental = true;
  CaptureEstimator inc(model, spec);
  spec.incremental = false;
  CaptureEstimator naive(model, spec);
  inc.warm_up();
  naive.warm_up();
  const int warm = spec.window_tokens;  // the window fills first; steady state is what a session sees
  const auto steps = synthetic_steps(warm + a.steps);
  std::vector<int64_t> inc_ns, naive_ns;  // per frame: one step's time / 4
  double max_diff_m = 0.0;
  for (size_t i = 0; i < steps.size(); ++i) {
    // Interleaved, so that both see the same machine state.
    const auto t0 = std::chrono::steady_clock::now();
    const auto pi = inc.push_step(steps[i]);
    const auto t1 = std::chrono::steady_clock::now();
    const auto pn = naive.push_step(steps[i]);
    const auto t2 = std::chrono::steady_clock::now();
    if (static_cast<int>(i) >= warm) {
      inc_ns.push_back(std::chrono::duration_cast<std::chrono::nanoseconds>(t1 - t0).count() / 4);
      naive_ns.push_back(std::chrono::duration_cast<std::chrono::nanoseconds>(t2 - t1).count() / 4);
      continue;
    }
    // While the window grows both align their inputs to frame 0, so the local pose (root-relative joints,
    // heading removed) must agree; once it slides each aligns to its own output's facing and they part.
    for (size_t k = 0; k < pi.size(); ++k) {
      const core::Mat3 Ri = core::rot_y(-facing_yaw(pi[k].p_world_m)), Rn = core::rot_y(-facing_yaw(pn[k].p_world_m));
      for (int j = 1; j < core::kBodyJoints; ++j) {
        const core::Vec3 di = Ri * (pi[k].p_world_m[j] - pi[k].p_world_m[0]);
        const core::Vec3 dn = Rn * (pn[k].p_world_m[j] - pn[k].p_world_m[0]);
        max_diff_m = std::max(max_diff_m, (di - dn).norm());
      }
    }
  }
  const auto ti = timing(inc_ns), tn = timing(naive_ns);
  const auto &pi = ti.pct, &pn = tn.pct;
  nlohmann::json j;
  j["compute_ms_per_frame_mean"] = ti.mean_ms;
  j["compute_ms_per_frame_p50"] = pi.p50_ms;
  j["compute_ms_per_frame_p99"] = pi.p99_ms;
  j["compute_ms_per_frame_max"] = pi.max_ms;
  j["naive_compute_ms_per_frame_mean"] = tn.mean_ms;
  j["naive_compute_ms_per_frame_p50"] = pn.p50_ms;
  j["naive_compute_ms_per_frame_p99"] = pn.p99_ms;
  j["speedup_vs_naive"] = pi.p50_ms > 0 ? static_cast<double>(pn.p50_ms / pi.p50_ms) : 0.0;
  j["timed_token_steps"] = pi.count;
  j["incremental_vs_naive_local_joint_diff_m_while_window_grows"] = max_diff_m;
  j["decoder_context_codes"] = model->vqvae->config().decoder_context_codes();
  j["window_tokens"] = spec.window_tokens;
  j["encoder_parameters"] = model->parameter_count();
  j["vqvae_parameters"] = model->vqvae->parameter_count();
  table += fmt::format(
      "compute per frame (one token step / 4), {} steady-state steps of a {}-token window, {} thread(s):\n"
      "  incremental  mean {:.3f}  p50 {:.3f}  p99 {:.3f}  max {:.3f} ms\n"
      "  naive        mean {:.3f}  p50 {:.3f}  p99 {:.3f}  max {:.3f} ms   (whole window decoded)\n"
      "  speedup {:.2f}x; local pose incremental vs naive while the window grows: max difference {:.2e} m\n",
      pi.count, spec.window_tokens, a.threads, ti.mean_ms, pi.p50_ms, pi.p99_ms, pi.max_ms, tn.mean_ms, pn.p50_ms,
      pn.p99_ms, pn.max_ms, j["speedup_vs_naive"].get<double>(), max_diff_m);
  return j;
}

// A live daemon in this process: the sim wearer in real time -> the capture estimator -> ZeroMQ; a
// subscriber here reads publish_t_ns - t_ns of every pose (newest sample of its token -> published).
nlohmann::json live_bench(const BenchModel& bm, const BenchArgs& a, std::string& table) {
  const std::string yaml = fmt::format(
      "log_level: warn\n"
      "model:\n  kind: capture\n  dir: {}\n  threads: {}\n"
      "publish:\n  pub_endpoint: tcp://127.0.0.1:0\n  control_endpoint: tcp://127.0.0.1:0\n  linger_ms: 100\n"
      "stream:\n  calibration:\n    window_s: 1.0\n"
      "imu:\n  - driver: sim\n    options:\n      locations: [H, LW, RW, LP, RP]\n      rate_hz: 60\n",
      bm.dir, a.threads);
  runtime::RuntimeOptions opt;
  opt.config = parse_daemon_config(yaml, "<bench>");
  // Steady state is what a session sees: after calibration (active sensors) and once the estimator's window
  // is full; the poses before it are cheaper and are reported apart.
  const int64_t full_window_frames = static_cast<int64_t>(opt.config.stream.window_tokens) * stream::kFramesPerToken;
  opt.estimators = daemon_estimators();
  runtime::set_log_level("warn");
  auto rt = std::make_unique<runtime::Runtime>(std::move(opt));
  zmq::context_t ctx(1);
  zmq::socket_t sub(ctx, zmq::socket_type::sub);
  sub.set(zmq::sockopt::subscribe, std::string(proto::kTopicPose));
  sub.set(zmq::sockopt::rcvtimeo, 200);
  sub.connect(rt->pub_endpoint());
  runtime::RunResult result;
  std::thread runner([&] { result = rt->run(a.live_s); });
  std::vector<int64_t> lat_ns, lat_steady_ns;
  std::optional<int64_t> first_calibrated_frame;
  uint64_t poses = 0, gaps = 0, last_seq = 0;
  try {
    const auto until = std::chrono::steady_clock::now() + std::chrono::duration<double>(a.live_s + 2.0);
    while (std::chrono::steady_clock::now() < until) {
      zmq::message_t topic, payload;
      if (!sub.recv(topic)) {
        if (!rt->running() && poses > 0) break;
        continue;
      }
      if (!topic.more() || !sub.recv(payload)) continue;
      v1::Pose p;
      if (!p.ParseFromArray(payload.data(), static_cast<int>(payload.size()))) continue;
      if (poses > 0 && p.seq() != last_seq + 1) ++gaps;
      last_seq = p.seq();
      ++poses;
      lat_ns.push_back(p.publish_t_ns() - p.t_ns());
      if (p.active_sensors() != 0 && !first_calibrated_frame) first_calibrated_frame = p.frame_index();
      if (first_calibrated_frame && p.frame_index() - *first_calibrated_frame >= full_window_frames) {
        lat_steady_ns.push_back(p.publish_t_ns() - p.t_ns());
      }
    }
  } catch (...) {
    rt->request_stop("bench: subscriber failed");
    runner.join();
    throw;
  }
  runner.join();
  if (result.exit_code != 0) throw std::runtime_error("bench: the live daemon failed (" + result.reason + ")");
  rt.reset();
  const auto pl = runtime::summarize_latency(lat_steady_ns, lat_steady_ns.size());
  const auto pa = runtime::summarize_latency(lat_ns, lat_ns.size());
  nlohmann::json j;
  j["publish_latency_ms_p50"] = pl.p50_ms;  // steady state (see above)
  j["publish_latency_ms_p99"] = pl.p99_ms;
  j["publish_latency_ms_max"] = pl.max_ms;
  j["publish_latency_steady_poses"] = lat_steady_ns.size();
  j["publish_latency_all_ms_p50"] = pa.p50_ms;  // every pose, from the first one before calibration
  j["publish_latency_all_ms_p99"] = pa.p99_ms;
  j["live_seconds"] = a.live_s;
  j["live_poses"] = poses;
  j["live_pose_rate_hz"] = a.live_s > 0 ? static_cast<double>(poses) / a.live_s : 0.0;
  j["live_seq_gaps"] = gaps;
  table += fmt::format(
      "live daemon, sim wearer (5 IMUs, 60 Hz, real time) for {:.0f} s: {} poses ({} seq gaps)\n"
      "  publish latency (newest sample of the token -> pose published), steady state ({} poses after\n"
      "  calibration and a full window): p50 {:.2f}  p99 {:.2f}  max {:.2f} ms; every pose: p50 {:.2f}  p99 {:.2f} ms\n"
      "  (poses come from the start, before calibration too; the 4 poses of a token share its newest sample;\n"
      "  with 100 poses or fewer p99 is the maximum)\n",
      a.live_s, poses, gaps, lat_steady_ns.size(), pl.p50_ms, pl.p99_ms, pl.max_ms, pa.p50_ms, pa.p99_ms);
  if (lat_steady_ns.empty()) {
    table += "  no pose reached steady state: --live-s of about 12 s or more lets the window fill after calibration\n";
  }
  return j;
}

int run_bench_stream(const BenchArgs& a) {
  // A path that cannot be written fails now, not after minutes of benchmarking.
  std::optional<std::ofstream> json_file;
  if (!a.json.empty() && !a.json_to_stdout()) {
    json_file.emplace(a.json);
    if (!*json_file) throw std::runtime_error(a.json + ": cannot write");
  }
  model::set_compute_threads(a.threads);
  torch::set_num_interop_threads(1);
  BenchModel bm = prepare_model(a);
  nlohmann::json out;
  // --model times that directory whatever --preset says: the output must not call it the preset.
  const std::string preset = a.model.empty() ? a.preset : "none (--model)";
  std::string table = fmt::format("ego4o bench stream: preset {}, weights {}\n", preset, bm.weights);
  try {
    out = compute_bench(bm, a, table);
    if (a.live_s > 0) out.update(live_bench(bm, a, table));
  } catch (...) {
    if (!bm.temp.empty()) fs::remove_all(bm.temp);
    throw;
  }
  if (!bm.temp.empty()) fs::remove_all(bm.temp);
  out["preset"] = preset;
  out["weights"] = bm.weights;
  out["threads"] = a.threads;
  out["torch_threads"] = torch::get_num_threads();
  out["blas_threads"] = model::blas_threads();  // 0: not OpenBLAS
  out["peak_rss_mb"] = peak_rss_mb();
  out["hardware_concurrency"] = std::thread::hardware_concurrency();
  table += fmt::format("peak resident memory {:.0f} MB\n", out["peak_rss_mb"].get<double>());
  if (a.json_to_stdout()) {
    std::cout << out.dump(2) << std::endl;
  } else {
    std::cout << table;
    if (json_file) {
      *json_file << out.dump(2) << "\n";
      json_file->close();
      if (!*json_file) throw std::runtime_error(a.json + ": write failed");
    }
  }
  return 0;
}

}  // namespace

void add_bench_command(CLI::App& app, int& rc) {
  auto* bench = app.add_subcommand("bench", "Benchmarks (docs/PERFORMANCE.md)");
  bench->require_subcommand(1);
  auto* cmd = bench->add_subcommand(
      "stream", "Streaming compute per frame (incremental vs naive) and live publish latency on the sim wearer");
  auto a = std::make_shared<BenchArgs>();
  cmd->add_option("--preset", a->preset, "Model sizes: cpu (models/default when present) or paper (untrained weights)")
      ->check(CLI::IsMember({"cpu", "paper"}));
  cmd->add_option("--model", a->model, "Time this model directory instead")->check(CLI::ExistingDirectory);
  cmd->add_option("--threads", a->threads, "Torch intra-op threads")->check(CLI::Range(1, 64));
  cmd->add_option("--steps", a->steps, "Timed token steps after the window has filled")->check(CLI::Range(1, 100000));
  cmd->add_option("--live-s", a->live_s, "Seconds of the live daemon run (0: skip it)")->check(CLI::Range(0.0, 3600.0));
  auto* json =
      cmd->add_option("--json", a->json, "Write the results as JSON to this file (without a value, or -: stdout)");
  json->expected(0, 1);
  cmd->callback([a, &rc, json] {
    a->json_flag = json->count() > 0;
    runtime::log_to_stderr();
    rc = run_bench_stream(*a);
  });
}

}  // namespace ego4o::daemon
