// Dataset inspection: what is in a built dataset and whether it looks physically sane.
#include "pipeline/dataset/inspect.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <sstream>

#include "pipeline/core/skeleton.h"
#include "pipeline/dataset/dataset.h"

namespace ego4o::dataset {

using nlohmann::json;

namespace {

// Bounds a real human motion stays within; a window outside them points at an import or retarget bug.
constexpr double kMaxJointSpeed_mps = 25.0;  // fast kicks and throws peak around 15-20 m/s
constexpr double kMaxFloorPenetration_m = 0.05;
constexpr double kMaxBoneLengthStd_m = 0.001;  // bones are rigid (the features use one skeleton)
// Synthetic IMU acceleration (the clean copy): punches and kicks peak at a few hundred m/s^2 on real wrists and
// ankles, the shared data at about 100 once its bad leading frames are gone; a source glitch (a jump between
// two frames) reads as thousands.
constexpr double kMaxImuAcc_mps2 = 200.0;

struct SplitSanity {
  long nan_values = 0;
  double max_speed_mps = 0;
  double min_height_m = 1e9;
  double max_bone_std_m = 0;
  std::map<int, double> clip_bone_std_m;  // worst bone, per clip
  std::map<int, double> clip_max_speed_mps;
  double max_imu_acc_mps2 = 0;
  std::map<int, double> clip_max_imu_acc_mps2;
};

SplitSanity check_split(const Split& s, double fps) {
  SplitSanity r;
  for (float v : s.features) r.nan_values += !std::isfinite(v);
  for (float v : s.imu) r.nan_values += !std::isfinite(v);
  for (float v : s.imu_noisy) r.nan_values += !std::isfinite(v);
  const auto parents = core::smpl_parents();
  for (int64_t w = 0; w < s.windows; ++w) {
    const float* J = s.window_joints(w);
    auto p = [&](int t, int j) {
      const float* q = J + (static_cast<size_t>(t) * kJoints + j) * 3;
      return core::Vec3(q[0], q[1], q[2]);
    };
    double worst_std = 0, max_speed = 0;
    for (int j = 1; j < kJoints; ++j) {
      double sum = 0, sum2 = 0;
      for (int t = 0; t < s.frames; ++t) {
        const double l = (p(t, j) - p(t, parents[j])).norm();
        sum += l;
        sum2 += l * l;
      }
      const double mean = sum / s.frames;
      worst_std = std::max(worst_std, std::sqrt(std::max(0.0, sum2 / s.frames - mean * mean)));
    }
    for (int t = 0; t < s.frames; ++t) {
      for (int j = 0; j < kJoints; ++j) {
        r.min_height_m = std::min(r.min_height_m, p(t, j).y());
        if (t > 0) max_speed = std::max(max_speed, (p(t, j) - p(t - 1, j)).norm() * fps);
      }
    }
    const int c = s.clip_id[w];
    if (!s.imu.empty()) {
      const float* imu = s.window_imu(w, false);
      double max_acc = 0;
      for (int64_t i = 0; i < static_cast<int64_t>(s.frames) * kImuLocations; ++i) {
        const float* a = imu + i * kImuValues;
        max_acc = std::max(max_acc, std::sqrt(double(a[0]) * a[0] + double(a[1]) * a[1] + double(a[2]) * a[2]));
      }
      r.clip_max_imu_acc_mps2[c] = std::max(r.clip_max_imu_acc_mps2[c], max_acc);
      r.max_imu_acc_mps2 = std::max(r.max_imu_acc_mps2, max_acc);
    }
    r.clip_bone_std_m[c] = std::max(r.clip_bone_std_m[c], worst_std);
    r.clip_max_speed_mps[c] = std::max(r.clip_max_speed_mps[c], max_speed);
    r.max_bone_std_m = std::max(r.max_bone_std_m, worst_std);
    r.max_speed_mps = std::max(r.max_speed_mps, max_speed);
  }
  return r;
}

}  // namespace

json inspect_dataset(const Dataset& d) {
  json rep;
  rep["dir"] = d.dir;
  rep["fps"] = d.fps;
  rep["window"] = d.window;
  rep["clips"] = d.clips.size();
  json problems = json::array();
  std::map<std::string, double> dur_train, dur_val;
  std::map<std::string, int> subj_train, subj_val;
  for (const auto& c : d.clips) {
    const std::string desc = c.description_id >= 0 ? d.descriptions[c.description_id] : "";
    (c.split == "train" ? dur_train : dur_val)[desc] += c.frames / d.fps;
    (c.split == "train" ? subj_train : subj_val)[c.subject] += 1;
  }
  for (const auto& [name, split] : {std::pair{"train", &d.train}, std::pair{"val", &d.val}}) {
    const SplitSanity s = check_split(*split, d.fps);
    json j = {{"windows", split->windows},
              {"frames_per_window", split->frames},
              {"seconds_of_windows", split->windows * split->frames / d.fps},
              {"noisy_imu", !split->imu_noisy.empty()},
              {"nan_values", s.nan_values},
              {"max_joint_speed_mps", s.max_speed_mps},
              {"min_joint_height_m", split->windows ? s.min_height_m : 0.0},
              {"max_bone_length_std_m", s.max_bone_std_m},
              {"max_imu_acc_mps2", s.max_imu_acc_mps2}};
    j["subjects"] = std::string(name) == "train" ? subj_train : subj_val;
    j["seconds_per_description"] = std::string(name) == "train" ? dur_train : dur_val;
    rep["splits"][name] = j;
    if (s.nan_values)
      problems.push_back(std::string(name) + ": " + std::to_string(s.nan_values) + " non-finite values");
    if (split->windows && s.min_height_m < -kMaxFloorPenetration_m) {
      problems.push_back(std::string(name) + ": a joint goes " + std::to_string(-s.min_height_m) +
                         " m below the floor");
    }
    for (const auto& [clip, v] : s.clip_max_speed_mps) {
      if (v > kMaxJointSpeed_mps) {
        problems.push_back(d.clips[clip].source + ": joint speed " + std::to_string(v) + " m/s");
      }
    }
    for (const auto& [clip, v] : s.clip_max_imu_acc_mps2) {
      if (v > kMaxImuAcc_mps2) {
        problems.push_back(d.clips[clip].source + ": IMU acceleration " + std::to_string(v) + " m/s^2");
      }
    }
    for (const auto& [clip, v] : s.clip_bone_std_m) {
      if (v > kMaxBoneLengthStd_m) {
        problems.push_back(d.clips[clip].source + ": bone length varies by " + std::to_string(v * 1000) + " mm");
      }
    }
  }
  // Feature statistics per HumanML3D group.
  const std::vector<std::pair<std::string, std::pair<int, int>>> groups = {
      {"root_yaw_vel", {0, 1}}, {"root_vel_xz", {1, 3}},   {"root_height", {3, 4}}, {"ric", {4, 67}},
      {"rot6d", {67, 193}},     {"local_vel", {193, 259}}, {"contacts", {259, 263}}};
  for (const auto& [g, r] : groups) {
    double m = 0, s = 0;
    for (int i = r.first; i < r.second; ++i) {
      m += d.mean[i];
      s += d.std[i];
    }
    const int n = r.second - r.first;
    rep["feature_stats"][g] = {{"mean", m / n}, {"std", s / n}};
  }
  rep["problems"] = problems;
  return rep;
}

std::string format_inspection(const json& r) {
  std::ostringstream o;
  // A window of `window` source frames yields fewer feature frames (velocities need a next frame, then a
  // multiple of 4): say both, as the trainers print the second.
  const auto& per_window =
      r["splits"]["train"].contains("frames_per_window") ? r["splits"]["train"]["frames_per_window"] : r["window"];
  o << "dataset " << r["dir"].get<std::string>() << ": " << r["clips"] << " clips at " << r["fps"]
    << " fps, windows of " << per_window << " feature frames (from " << r["window"] << " source frames)\n";
  for (const auto& name : {"train", "val"}) {
    const auto& s = r["splits"][name];
    char line[256];
    std::snprintf(line, sizeof line, "  %-5s %6ld windows (%.1f min of windows), %zu subjects, noisy IMUs: %s\n", name,
                  s["windows"].get<long>(), s["seconds_of_windows"].get<double>() / 60.0, s["subjects"].size(),
                  s["noisy_imu"].get<bool>() ? "yes" : "no");
    o << line;
    std::snprintf(line, sizeof line,
                  "        max joint speed %.2f m/s, lowest joint %.3f m, bone length std <= %.4f mm, NaNs %ld, "
                  "max IMU acceleration %.0f m/s^2\n",
                  s["max_joint_speed_mps"].get<double>(), s["min_joint_height_m"].get<double>(),
                  1000 * s["max_bone_length_std_m"].get<double>(), s["nan_values"].get<long>(),
                  s.value("max_imu_acc_mps2", 0.0));
    o << line;
    std::vector<std::pair<double, std::string>> durs;
    for (const auto& [k, v] : s["seconds_per_description"].items()) durs.emplace_back(v.get<double>(), k);
    std::sort(durs.rbegin(), durs.rend());
    o << "        seconds per description:\n";
    for (const auto& [sec, k] : durs) {
      std::snprintf(line, sizeof line, "          %7.1f  %s\n", sec, k.substr(0, 70).c_str());
      o << line;
    }
  }
  o << "  feature statistics (mean / pooled std per group):\n";
  for (const auto& [g, v] : r["feature_stats"].items()) {
    char line[160];
    std::snprintf(line, sizeof line, "    %-13s %10.5f %10.5f\n", g.c_str(), v["mean"].get<double>(),
                  v["std"].get<double>());
    o << line;
  }
  if (r["problems"].empty()) {
    o << "  sanity: no problems found\n";
  } else {
    o << "  sanity: " << r["problems"].size() << " problem(s):\n";
    for (const auto& p : r["problems"]) o << "    - " << p.get<std::string>() << "\n";
  }
  return o.str();
}

}  // namespace ego4o::dataset
