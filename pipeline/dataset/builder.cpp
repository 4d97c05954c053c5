// Dataset building: import, retarget, synthesise IMUs, resample, window, align, featurise, write.
#include "pipeline/dataset/builder.h"

#include <spdlog/spdlog.h>
#include <nlohmann/json.hpp>

#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <future>
#include <map>
#include <stdexcept>

#include "daemon/version.h"
#include "pipeline/core/skeleton.h"
#include "pipeline/dataset/dataset.h"
#include "pipeline/features/humanml3d.h"
#include "pipeline/features/mirror.h"
#include "pipeline/features/stats.h"
#include "pipeline/imu/resample.h"
#include "pipeline/imu/synthesize.h"
#include "pipeline/mocap/retarget.h"

namespace ego4o::dataset {

namespace fs = std::filesystem;
using nlohmann::json;

core::SmplMotion mirror_motion(const core::SmplMotion& m) {
  core::SmplMotion out = m;
  out.joints = features::mirror_joints(m.joints);
  const core::Mat3 M = core::Vec3(-1, 1, 1).asDiagonal();
  const int J = m.joints.joints;
  for (int t = 0; t < m.frames(); ++t) {
    for (int j = 0; j < J; ++j) out.rot(t, j) = M * m.rot(t, core::kSmplMirror[j]) * M;
  }
  return out;
}

namespace {

constexpr int kFeatureRowsMultiple = 4;

// One window ready to write: features (frames x 263), aligned joints (frames x 22 x 3), IMUs.
struct Window {
  std::vector<float> features, joints, imu, imu_noisy;
  int start = 0;
  bool mirrored = false;
  double speed = 1.0;
};

struct ClipResult {
  bool ok = false;
  std::string error;
  int frames = 0;  // at the dataset fps
  double source_fps = 0;
  std::string description, text;
  std::vector<Window> windows;
  int windows_dropped = 0;   // held a non-finite value (NaN or inf in the source, or degenerate geometry)
  std::string dropped_what;  // which arrays, for the note: "source motion; imu, imu_noisy"
  double min_bone_len_m = 0, max_bone_var_m = 0;

  void note_dropped(const std::string& what) {
    ++windows_dropped;
    if (dropped_what.find(what) == std::string::npos) dropped_what += (dropped_what.empty() ? "" : "; ") + what;
  }
};

bool all_finite(const std::vector<float>& v) {
  for (float x : v)
    if (!std::isfinite(x)) return false;
  return true;
}

void pack_imu(const imu::ImuTracks& tracks, const features::CanonicalTransform& tf, int start, int frames,
              std::vector<float>& out) {
  out.assign(static_cast<size_t>(frames) * kImuLocations * kImuValues, 0.f);
  for (int f = 0; f < frames; ++f) {
    for (int l = 0; l < kImuLocations; ++l) {
      const auto& s = tracks.sensor[l];
      const int k = start + f;
      float* dst = &out[(static_cast<size_t>(f) * kImuLocations + l) * kImuValues];
      if (k >= tracks.frames || !s.valid[k]) continue;  // absent: all zeros (conventions.md)
      const core::Vec3 a = tf.direction(s.acc_world_mps2[k]);
      const core::Mat3 R = tf.rotation(s.R_world_sensor[k]);
      for (int i = 0; i < 3; ++i) dst[i] = static_cast<float>(a[i]);
      for (int r = 0; r < 3; ++r)
        for (int c = 0; c < 3; ++c) dst[3 + 3 * r + c] = static_cast<float>(R(r, c));
    }
  }
}

void cut_windows(const core::SmplMotion& m30, const imu::ImuTracks& clean30, const imu::ImuTracks* noisy30, int window,
                 int stride, bool mirrored, double speed, const features::FeatureExtractor& extractor,
                 ClipResult& out) {
  const int total = std::min(m30.frames(), clean30.frames);
  const int rows = ((window - 1) / kFeatureRowsMultiple) * kFeatureRowsMultiple;
  for (int s = 0; s + window <= total; s += stride) {
    core::JointSeq w(window, core::kBodyJoints);
    bool source_finite = true;
    for (int t = 0; t < window; ++t) {
      for (int j = 0; j < core::kBodyJoints; ++j) {
        w.at(t, j) = m30.joints.at(s + t, j);
        source_finite &= w.at(t, j).allFinite() && (m30.R_world_bone.empty() || m30.rot(s + t, j).allFinite());
      }
    }
    // Checked before featurising: the uniform-skeleton fit can turn a NaN position into finite nonsense.
    if (!source_finite) {
      out.note_dropped("source motion");
      continue;
    }
    const features::Extraction ex = extractor.extract(w);
    Window win;
    win.start = s;
    win.mirrored = mirrored;
    win.speed = speed;
    win.features.assign(ex.features.data.begin(), ex.features.data.begin() + static_cast<long>(rows) * kFeatureDim);
    win.joints.resize(static_cast<size_t>(rows) * kJoints * 3);
    for (int t = 0; t < rows; ++t)
      for (int j = 0; j < kJoints; ++j)
        for (int i = 0; i < 3; ++i)
          win.joints[(static_cast<size_t>(t) * kJoints + j) * 3 + i] =
              static_cast<float>(ex.canonical.joints.at(t, j)[i]);
    pack_imu(clean30, ex.canonical.transform, s, rows, win.imu);
    if (noisy30) pack_imu(*noisy30, ex.canonical.transform, s, rows, win.imu_noisy);
    // A window with a NaN would poison the feature statistics and every batch it lands in: left out, and
    // counted in the clip's entry and the build notes so the source can be fixed.
    std::string bad;
    const std::pair<const char*, const std::vector<float>*> arrays[] = {
        {"features", &win.features}, {"joints", &win.joints}, {"imu", &win.imu}, {"imu_noisy", &win.imu_noisy}};
    for (const auto& [name, values] : arrays) {
      if (!all_finite(*values)) bad += std::string(bad.empty() ? "" : ", ") + name;
    }
    if (bad.empty()) {
      out.windows.push_back(std::move(win));
    } else {
      out.note_dropped(bad);
    }
  }
}

uint64_t mix_seed(uint64_t a, uint64_t b) {
  uint64_t x = a * 0x9e3779b97f4a7c15ULL + b + 0x632be59bd9b4e019ULL;
  x ^= x >> 31;
  x *= 0xbf58476d1ce4e5b9ULL;
  return x ^ (x >> 29);
}

ClipResult process_clip(const SourceFile& file, size_t index, const BuildOptions& o, const ClipLoader& loader,
                        const features::FeatureExtractor& extractor) {
  ClipResult r;
  try {
    LoadedClip clip = loader(file);
    r.source_fps = clip.motion.fps;
    r.description = clip.description;
    r.text = clip.text;
    const bool train = file.split == "train";
    const int stride = train ? o.stride : (o.val_stride > 0 ? o.val_stride : o.window);
    const int variants = (train && o.mirror) ? 2 : 1;
    const std::vector<double> speeds = train ? o.speeds : std::vector<double>{1.0};
    for (size_t si = 0; si < speeds.size(); ++si) {
      for (int v = 0; v < variants; ++v) {
        core::SmplMotion m = v == 0 ? clip.motion : mirror_motion(clip.motion);
        // Replaying the same samples at speed s is declaring the source rate s times higher; everything
        // downstream (IMU synthesis, resampling) then sees the faster motion.
        m.fps *= speeds[si];
        // Accelerations at the source rate, before resampling (imu-synthesis.md §2).
        const imu::ImuTracks clean = imu::synthesize(m);
        const core::SmplMotion m30 = mocap::resample(m, o.fps);
        const imu::ImuTracks clean30 = imu::resample(clean, o.fps);
        std::optional<imu::ImuTracks> noisy30;
        if (o.noise) {
          // As a live sample travels: the device samples at its own rate, its noise is defined there,
          // and the pipeline resamples to the model rate (docs/DATA.md "IMU noise model").
          imu::ImuTracks noisy = imu::resample(clean, o.device_rate_hz);
          // The as-recorded copy keeps the seed of a build without speed copies, so adding copies changes no
          // existing window.
          const uint64_t seed = mix_seed(o.seed, index * 2 + v);
          imu::apply_noise(noisy, o.noise_config, speeds[si] == 1.0 ? seed : mix_seed(seed, si + 1));
          noisy30 = imu::resample(noisy, o.fps, imu::ResampleOptions{o.noisy_max_gap_s});
        }
        if (v == 0 && (si == 0 || speeds[si] == 1.0)) r.frames = m30.frames();  // as recorded, where built
        cut_windows(m30, clean30, noisy30 ? &*noisy30 : nullptr, o.window, stride, v == 1, speeds[si], extractor, r);
      }
    }
    r.ok = true;
  } catch (const std::exception& e) {
    r.error = e.what();
  }
  return r;
}

class SplitWriter {
 public:
  SplitWriter(const fs::path& dir, bool noisy) : dir_(dir), noisy_(noisy) {
    fs::create_directories(dir);
    features_.open(dir / "features.f32", std::ios::binary);
    joints_.open(dir / "joints.f32", std::ios::binary);
    imu_.open(dir / "imu.f32", std::ios::binary);
    if (noisy) imu_noisy_.open(dir / "imu_noisy.f32", std::ios::binary);
    if (!features_ || !joints_ || !imu_ || (noisy && !imu_noisy_)) {
      throw std::runtime_error(dir.string() + ": cannot create the tensor files");
    }
  }
  void add(const Window& w, int clip, int description, const std::string& subject) {
    write(features_, w.features);
    write(joints_, w.joints);
    write(imu_, w.imu);
    if (noisy_) write(imu_noisy_, w.imu_noisy);
    clip_.push_back(clip);
    description_.push_back(description);
    subject_.push_back(subject);
    start_.push_back(w.start);
    mirrored_.push_back(w.mirrored);
    speed_.push_back(w.speed);
  }
  long windows() const { return static_cast<long>(clip_.size()); }
  void close() {
    features_.close();
    joints_.close();
    imu_.close();
    if (noisy_) imu_noisy_.close();
    json j = {{"clip", clip_},   {"description", description_}, {"subject", subject_},
              {"start", start_}, {"mirrored", mirrored_},       {"speed", speed_}};
    std::ofstream(dir_ / "windows.json") << j.dump() << "\n";
  }

 private:
  static void write(std::ofstream& f, const std::vector<float>& v) {
    f.write(reinterpret_cast<const char*>(v.data()), static_cast<std::streamsize>(v.size() * sizeof(float)));
    if (!f) throw std::runtime_error("write failed (disk full?)");
  }
  fs::path dir_;
  bool noisy_;
  std::ofstream features_, joints_, imu_, imu_noisy_;
  std::vector<int> clip_, description_, start_;
  std::vector<std::string> subject_;
  std::vector<bool> mirrored_;
  std::vector<double> speed_;
};

json split_entry(const SplitWriter& w, int frames, bool noisy) {
  json files = {{"features", {{"file", "features.f32"}, {"shape", {w.windows(), frames, kFeatureDim}}}},
                {"joints", {{"file", "joints.f32"}, {"shape", {w.windows(), frames, kJoints, 3}}}},
                {"imu", {{"file", "imu.f32"}, {"shape", {w.windows(), frames, kImuLocations, kImuValues}}}}};
  if (noisy)
    files["imu_noisy"] = {{"file", "imu_noisy.f32"}, {"shape", {w.windows(), frames, kImuLocations, kImuValues}}};
  return {{"windows", w.windows()}, {"files", files}};
}

json noise_json(const imu::NoiseConfig& n) {
  return {{"enabled", n.enabled},
          {"acc_noise_density_ug_rthz", n.acc_noise_density_ug_rthz},
          {"acc_bias_min_mps2", n.acc_bias_min_mps2},
          {"acc_bias_max_mps2", n.acc_bias_max_mps2},
          {"acc_bias_walk_mps2_rts", n.acc_bias_walk_mps2_rts},
          {"ori_white_deg", n.ori_white_deg},
          {"ori_error_deg", n.ori_error_deg},
          {"ori_error_tau_s", n.ori_error_tau_s},
          {"yaw_drift_min_deg_min", n.yaw_drift_min_deg_min},
          {"yaw_drift_max_deg_min", n.yaw_drift_max_deg_min},
          {"mount_max_deg", n.mount_max_deg},
          {"heading_max_deg", n.heading_max_deg},
          {"timestamp_jitter_ms", n.timestamp_jitter_ms},
          {"drop_prob", n.drop_prob},
          {"drop_burst_rate_hz", n.drop_burst_rate_hz},
          {"drop_burst_min_s", n.drop_burst_min_s},
          {"drop_burst_max_s", n.drop_burst_max_s}};
}

}  // namespace

BuildSummary build_dataset(const BuildOptions& o, const ClipLoader& loader, const ProgressFn& progress) {
  const auto t0 = std::chrono::steady_clock::now();
  auto say = [&](const std::string& s) {
    if (progress) progress(s);
  };
  if (o.window < 9) throw std::invalid_argument("--window must be at least 9 frames");
  if (o.stride < 1) throw std::invalid_argument("--stride must be >= 1");
  if (!(o.fps > 0)) throw std::invalid_argument("--fps must be > 0");
  if (o.speeds.empty()) throw std::invalid_argument("--speeds needs at least one value (1 = no augmentation)");
  for (double sp : o.speeds) {
    if (!(sp >= 0.25 && sp <= 4.0)) throw std::invalid_argument("--speeds: each value must be in [0.25, 4]");
  }
  BuildSummary sum;
  std::vector<SourceFile> files = discover_sources(o.inputs, &sum.notes);
  if (files.empty()) throw std::runtime_error("no motion files (.amc, .bvh, exp-map .txt) under the inputs");
  SplitOptions split = o.split;
  split.seed = o.seed;
  assign_splits(files, split);
  for (const auto& n : sum.notes) say("note: " + n);

  const int rows = ((o.window - 1) / kFeatureRowsMultiple) * kFeatureRowsMultiple;
  const fs::path out(o.out_dir);
  fs::create_directories(out);
  SplitWriter train(out / "train", o.noise), val(out / "val", o.noise);
  features::StatsAccumulator stats;
  const features::FeatureExtractor extractor;

  json clips = json::array();
  std::map<std::pair<std::string, std::string>, int> desc_ids;
  json descriptions = json::array();
  const int threads = std::max(1, o.threads);
  for (size_t base = 0; base < files.size(); base += threads) {
    std::vector<std::future<ClipResult>> jobs;
    for (size_t i = base; i < std::min(files.size(), base + threads); ++i) {
      jobs.push_back(std::async(std::launch::async, process_clip, std::cref(files[i]), i, std::cref(o),
                                std::cref(loader), std::cref(extractor)));
    }
    for (size_t k = 0; k < jobs.size(); ++k) {
      const size_t i = base + k;
      const SourceFile& f = files[i];
      ClipResult r = jobs[k].get();
      if (!r.ok) {
        ++sum.clips_failed;
        sum.notes.push_back(f.path + ": skipped: " + r.error);
        say("[" + std::to_string(i + 1) + "/" + std::to_string(files.size()) + "] FAILED " + f.path + ": " + r.error);
        continue;
      }
      const auto key = std::make_pair(r.description, r.text);
      auto it = desc_ids.find(key);
      if (it == desc_ids.end()) {
        it = desc_ids.emplace(key, static_cast<int>(descriptions.size())).first;
        descriptions.push_back({{"description", r.description}, {"text", r.text}});
      }
      const int clip_id = static_cast<int>(clips.size());
      SplitWriter& w = f.split == "train" ? train : val;
      for (const auto& win : r.windows) {
        w.add(win, clip_id, it->second, f.subject);
        if (f.split == "train") {
          features::FeatureSeq fs_rows(rows);
          fs_rows.data = win.features;
          stats.add(fs_rows);
        }
      }
      json clip = {{"source", f.path},           {"format", format_name(f.format)},
                   {"corpus", f.corpus},         {"subject", f.subject},
                   {"split", f.split},           {"source_fps", r.source_fps},
                   {"frames", r.frames},         {"description", it->second},
                   {"windows", r.windows.size()}};
      if (r.windows_dropped > 0) {
        clip["windows_dropped"] = r.windows_dropped;
        sum.windows_dropped += r.windows_dropped;
        const std::string note = f.path + ": " + std::to_string(r.windows_dropped) +
                                 " window(s) dropped: non-finite values in " + r.dropped_what;
        sum.notes.push_back(note);
        say("note: " + note);
      }
      clips.push_back(std::move(clip));
      ++sum.clips;
      const double el = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      const double eta = el / static_cast<double>(i + 1) * static_cast<double>(files.size() - i - 1);
      char line[512];
      std::snprintf(line, sizeof line, "[%zu/%zu] %-5s %-12s %5d frames %4zu windows  %s  (%.0f s, ETA %.0f s)", i + 1,
                    files.size(), f.split.c_str(), f.subject.c_str(), r.frames, r.windows.size(),
                    fs::path(f.path).filename().string().c_str(), el, eta);
      say(line);
    }
  }
  train.close();
  val.close();
  if (train.windows() == 0) throw std::runtime_error("no training windows: are the clips shorter than --window?");
  const features::FeatureStats st = stats.finish();

  sum.train_windows = train.windows();
  sum.val_windows = val.windows();
  sum.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  json manifest = {
      {"format", "ego4o-dataset"},
      {"version", kDatasetVersion},
      {"ego4o_version", kVersion},
      {"fps", o.fps},
      {"window", o.window},
      {"frames_per_window", rows},
      {"stride", o.stride},
      {"val_stride", o.val_stride > 0 ? o.val_stride : o.window},
      {"feature_dim", kFeatureDim},
      {"feature_definition", "HumanML3D 263-d (process_file, uniform skeleton on), ../shared/notes/humanml3d.md"},
      {"foot_contact_threshold_m2", features::kDefaultContactThreshold_m2},
      {"foot_contact_note", "HumanML3D's 20 fps threshold kept at 30 fps, as the Ego4o code does"},
      {"alignment",
       "per window: floor to y=0, first-frame root to x=z=0, first-frame facing to +Z; "
       "applied to joints, IMU accelerations and rotations together"},
      {"imu_layout",
       "per location H, LW, RW, LP, RP: free acceleration world m/s^2 (3), R_world_sensor row-major (9); "
       "absent = zeros"},
      {"mirror", o.mirror},
      {"speeds", o.speeds},
      {"device_rate_hz", o.device_rate_hz},
      {"noisy_max_gap_s", o.noisy_max_gap_s},
      {"noise", noise_json(o.noise ? o.noise_config : imu::NoiseConfig::off())},
      {"seed", o.seed},
      {"split",
       {{"by", split.by},
        {"val_subjects", split.val_subjects},
        {"val_fraction", split.val_fraction},
        {"eval_only_corpora", split.eval_only_corpora}}},
      {"stats",
       {{"mean", st.mean},
        {"std", st.std},
        {"rows", stats.rows()},
        {"pooling", "HumanML3D per-group mean of per-dimension std, no feat_bias"}}},
      {"descriptions", descriptions},
      {"clips", clips},
      {"splits", {{"train", split_entry(train, rows, o.noise)}, {"val", split_entry(val, rows, o.noise)}}},
      {"build",
       {{"seconds", sum.seconds},
        {"clips_failed", sum.clips_failed},
        {"windows_dropped", sum.windows_dropped},
        {"notes", sum.notes}}}};
  std::ofstream(out / "manifest.json") << manifest.dump(1) << "\n";
  return sum;
}

}  // namespace ego4o::dataset
