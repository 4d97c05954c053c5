// Dataset building without the shared data: discovery, splits, mirroring, windows, alignment, loading.
#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <functional>
#include <nlohmann/json.hpp>

#include "pipeline/core/skeleton.h"
#include "pipeline/dataset/builder.h"
#include "pipeline/dataset/catalog.h"
#include "pipeline/dataset/dataset.h"
#include "pipeline/dataset/inspect.h"
#include "pipeline/dataset/sha256.h"
#include "tests/test_motion_support.h"
#include "tests/test_support.h"

using namespace ego4o;
using core::Mat3;
using core::Vec3;

namespace {

// A walking-like motion by forward kinematics: swinging thighs and arms, a heading and forward travel.
core::SmplMotion synthetic_motion(int frames, double fps, double heading_rad, double phase = 0.0) {
  auto m = test::motion_by_fk(frames, fps, [&](double s) {
    test::FkPose p;
    const double w = 2 * M_PI * 1.1;
    p.local[0] = core::rot_y(heading_rad) * core::rot_x(0.05 * std::sin(w * s));
    p.local[core::kLHip] = core::rot_x(0.5 * std::sin(w * s + phase));
    p.local[core::kRHip] = core::rot_x(-0.5 * std::sin(w * s + phase));
    p.local[core::kLKnee] = core::rot_x(0.4 + 0.4 * std::sin(w * s + 1));
    p.local[core::kRKnee] = core::rot_x(0.4 - 0.4 * std::sin(w * s + 1));
    p.local[core::kLShoulder] = core::rot_z(-1.2) * core::rot_x(0.4 * std::sin(w * s));
    p.local[core::kRShoulder] = core::rot_z(1.2) * core::rot_x(-0.4 * std::sin(w * s));
    p.local[core::kLElbow] = core::rot_y(0.6 + 0.2 * std::sin(w * s));
    p.local[core::kRElbow] = core::rot_y(-0.6 - 0.2 * std::sin(w * s));
    p.local[core::kNeck] = core::rot_y(0.3 * std::sin(0.5 * w * s));
    p.pelvis_m = core::rot_y(heading_rad) * Vec3(0.3, 0, 1.2 * s) + Vec3(0.5, 0.95 + 0.02 * std::sin(2 * w * s), -1.0);
    return p;
  });
  double min_y = 1e9;
  for (const auto& p : m.joints.p_m) min_y = std::min(min_y, p.y());
  for (auto& p : m.joints.p_m) p.y() -= min_y;
  return m;
}

void touch(const std::filesystem::path& p, const std::string& text = "x") {
  std::filesystem::create_directories(p.parent_path());
  std::ofstream(p) << text;
}

std::string expmap_row() {
  std::string s;
  for (int i = 0; i < 117; ++i) s += (i ? "," : "") + std::string("0.0");
  return s + "\n";
}

}  // namespace

TEST_CASE("sha256 of known strings", "[dataset]") {
  CHECK(dataset::sha256_hex("") == "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855");
  CHECK(dataset::sha256_hex("abc") == "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad");
  CHECK(dataset::sha256_hex(std::string(1000, 'a')) ==
        "41edece42d63e8d9bf515a9ba6932e1c20cbc9f5a5d134645adb5db1b9737ea3");
}

TEST_CASE("sources are found, named, de-duplicated and split by subject", "[dataset]") {
  const auto dir = test::temp_dir("catalog");
  touch(dir / "cmu/07/07.asf");
  touch(dir / "cmu/07/07_03.amc");
  touch(dir / "cmu/09/09.asf");
  touch(dir / "cmu/09/09_06.amc");
  touch(dir / "cmu/64/64.asf");
  touch(dir / "cmu/64/64_01.amc");
  touch(dir / "bvh/fixtures/cmu-daz-09_06.bvh");  // the same trial as 09_06.amc
  touch(dir / "bvh/daz/02/02_01.bvh");
  touch(dir / "bvh/fixtures/smpl22-template-momask.bvh");
  touch(dir / "bvh/bandai-namco-1/data/dataset-1_walk_happy_001.bvh");
  touch(dir / "hdm/asf/HDM_mm.asf");
  touch(dir / "hdm/squat1Reps/HDM_mm_squat1Reps_001_120.amc");
  touch(dir / "hdm/asf/HDM_bd.asf");
  touch(dir / "hdm/squat1Reps/HDM_bd_squat1Reps_001_120.amc");
  touch(dir / "exp/cmu_mocap/test/walking/walking_1.txt", expmap_row());
  touch(dir / "exp/cmu_mocap/train/walking/walking_2.txt", expmap_row());
  touch(dir / "notes.txt", "not motion\n");
  std::vector<std::string> notes;
  auto files = dataset::discover_sources({dir.string()}, &notes);
  std::map<std::string, dataset::SourceFile> by_subject_trial;
  for (const auto& f : files) by_subject_trial[f.trial] = f;
  CHECK(files.size() == 9);
  REQUIRE(by_subject_trial.count("cmu:09_06"));
  CHECK(by_subject_trial["cmu:09_06"].format == dataset::SourceFormat::kAmc);  // AMC kept over the BVH copy
  CHECK(by_subject_trial["cmu:07_03"].subject == "cmu-07");
  CHECK(by_subject_trial["cmu:07_03"].asf_path.find("07.asf") != std::string::npos);
  CHECK(by_subject_trial["hdm05:HDM_mm_squat1Reps_001_120"].asf_path.find("HDM_mm.asf") != std::string::npos);
  CHECK(by_subject_trial["cmu:02_01"].format == dataset::SourceFormat::kBvh);
  CHECK(by_subject_trial["expmap:test/walking/walking_1"].subject == "expmap-test");
  CHECK(notes.size() == 2);  // the duplicate and the template

  dataset::assign_splits(files, dataset::SplitOptions{});
  std::map<std::string, std::string> split;
  for (const auto& f : files) split[f.subject] = f.split;
  CHECK(split["cmu-07"] == "val");
  CHECK(split["cmu-09"] == "train");
  CHECK(split["cmu-64"] == "train");
  CHECK(split["hdm05-mm"] == "val");
  CHECK(split["hdm05-bd"] == "train");
  CHECK(split["expmap-test"] == "val");
  CHECK(split["expmap-train"] == "train");
  CHECK(split["bandai"] == "val");  // evaluation only (licence)
  // A subject is never in both splits, also when splitting by file.
  dataset::SplitOptions by_file;
  by_file.by = "file";
  by_file.val_fraction = 0.5;
  dataset::assign_splits(files, by_file);
  int val = 0;
  for (const auto& f : files) val += f.split == "val";
  CHECK(val >= 4);
  // An AMC without its skeleton is found and fails when it is loaded, naming the file, like any unreadable clip
  // (the build goes on); a BVH of the same trial is kept instead of it.
  touch(dir / "lonely/99_01.amc");
  const auto lonely = dataset::discover_sources({(dir / "lonely").string()}, nullptr);
  REQUIRE(lonely.size() == 1);
  CHECK(lonely[0].asf_path.empty());
  CHECK_THROWS_WITH(dataset::load_clip(lonely[0]),
                    Catch::Contains("99_01.amc") && Catch::Contains("no .asf skeleton found"));
  touch(dir / "lonely2/99_02.amc");
  touch(dir / "lonely2/99_02.bvh");
  const auto pair = dataset::discover_sources({(dir / "lonely2").string()}, nullptr);
  REQUIRE(pair.size() == 1);
  CHECK(pair[0].format == dataset::SourceFormat::kBvh);
  CHECK_THROWS_WITH(dataset::discover_sources({(dir / "nope").string()}, nullptr), Catch::Contains("nope"));
}

TEST_CASE("source discovery survives a symlink loop and finds exp-map files that start with a blank line",
          "[dataset]") {
  const auto dir = test::temp_dir("catalog_walk");
  touch(dir / "in/x/02_01.bvh");
  touch(dir / "in/exp/cmu_mocap/test/walking/walking_3.txt", "\n" + expmap_row());
  std::error_code ec;
  std::filesystem::create_directory_symlink("..", dir / "in/x/up", ec);  // in/x/up/x/up/... for ever
  REQUIRE_FALSE(ec);
  std::vector<std::string> notes;
  const auto files = dataset::discover_sources({(dir / "in").string()}, &notes);
  REQUIRE(files.size() == 2);
  CHECK(files[0].format == dataset::SourceFormat::kExpmapCsv);
  CHECK(files[1].trial == "cmu:02_01");
}

TEST_CASE("mirroring a motion twice is the identity and keeps T-pose rotations identity", "[dataset]") {
  const auto m = synthetic_motion(20, 30, 0.4);
  const auto mm = dataset::mirror_motion(dataset::mirror_motion(m));
  for (size_t i = 0; i < m.joints.p_m.size(); ++i) CHECK((mm.joints.p_m[i] - m.joints.p_m[i]).norm() < 1e-12);
  for (size_t i = 0; i < m.R_world_bone.size(); ++i) CHECK((mm.R_world_bone[i] - m.R_world_bone[i]).norm() < 1e-12);
  const auto mir = dataset::mirror_motion(m);
  // The mirrored left wrist is the original right wrist with x negated.
  CHECK(mir.joints.at(5, core::kLWrist).isApprox(Vec3(-1, 1, 1).cwiseProduct(m.joints.at(5, core::kRWrist))));
  // Mirrored rotations are proper rotations and carry the mirrored rest bone (the right forearm's offset
  // with x negated: the SMPL template is not exactly symmetric) onto the mirrored bone.
  const Mat3 R = mir.rot(5, core::kLElbow);
  CHECK(std::abs(R.determinant() - 1) < 1e-9);
  const Vec3 bone = mir.joints.at(5, core::kLWrist) - mir.joints.at(5, core::kLElbow);
  const Vec3 mirrored_rest = Vec3(-1, 1, 1).cwiseProduct(core::kSmplRestOffsets[core::kRWrist]);
  CHECK((R * mirrored_rest - bone).norm() < 1e-9);
}

namespace {

dataset::BuildOptions small_options(const std::filesystem::path& out, const std::vector<std::string>& inputs) {
  dataset::BuildOptions o;
  o.inputs = inputs;
  o.out_dir = out.string();
  o.stride = 20;
  o.threads = 2;
  return o;
}

}  // namespace

TEST_CASE("the noisy IMUs bridge dropouts up to the live resampler's gap, as a live stream does", "[dataset]") {
  const auto dir = test::temp_dir("build_gaps_src");
  touch(dir / "cmu/64/64.asf");
  touch(dir / "cmu/64/64_01.amc");
  auto loader = [](const dataset::SourceFile&) {
    dataset::LoadedClip c;
    c.motion = synthetic_motion(960, 120.0, 0.0);
    c.description = "walk";
    return c;
  };
  // Dropout bursts of 0.2-0.3 s, one every 2 s on average, and no isolated drops.
  auto zero_frames = [&](double max_gap_s, const char* name) {
    const auto out = test::temp_dir(name);
    auto o = small_options(out, {dir.string()});
    o.noisy_max_gap_s = max_gap_s;
    o.noise_config.drop_prob = 0.0;
    o.noise_config.drop_burst_rate_hz = 0.5;
    o.noise_config.drop_burst_min_s = 0.2;
    o.noise_config.drop_burst_max_s = 0.3;
    dataset::build_dataset(o, loader, [](const std::string&) {});
    const auto d = dataset::load_dataset(out.string());
    int64_t zeros = 0;
    const auto& s = d.train.windows ? d.train : d.val;
    for (size_t i = 0; i + dataset::kImuValues <= s.imu_noisy.size(); i += dataset::kImuValues) {
      bool all_zero = true;
      for (int k = 3; k < dataset::kImuValues; ++k) all_zero = all_zero && s.imu_noisy[i + k] == 0.0f;
      zeros += all_zero;  // a sensor-frame whose rotation is all zeros: a dropout left in
    }
    return zeros;
  };
  CHECK(zero_frames(0.1, "build_gaps_01") > 0);  // the clean resampler's limit leaves the bursts as zeros
  CHECK(zero_frames(dataset::BuildOptions{}.noisy_max_gap_s, "build_gaps_default") == 0);
}

TEST_CASE("a dataset builds, loads and passes inspection", "[dataset]") {
  const auto dir = test::temp_dir("build_src");
  touch(dir / "cmu/64/64.asf");
  touch(dir / "cmu/64/64_01.amc");
  touch(dir / "cmu/64/64_02.amc");
  touch(dir / "cmu/07/07.asf");
  touch(dir / "cmu/07/07_01.amc");
  const auto out = test::temp_dir("build_out");
  auto loader = [](const dataset::SourceFile& f) {
    dataset::LoadedClip c;
    const double heading = f.path.find("64_02") != std::string::npos ? 1.0 : -0.3;
    c.motion = synthetic_motion(960, 120.0, heading);  // 8 s at 120 Hz -> 240 frames at 30 fps
    c.description = f.path.find("07_") != std::string::npos ? "walk" : "dance";
    return c;
  };
  std::vector<std::string> lines;
  const auto sum = dataset::build_dataset(small_options(out, {dir.string()}), loader,
                                          [&](const std::string& l) { lines.push_back(l); });
  CHECK(sum.clips == 3);
  CHECK(sum.clips_failed == 0);
  CHECK(lines.size() >= 3);
  // 8 s -> 240 frames at 30 fps (resampled from 120 Hz: frames 0..956/4 -> 240), windows of 150 every 20:
  // 5 per clip, two clips and their mirrors in train; the val clip uses non-overlapping windows: 1.
  const auto d = dataset::load_dataset(out.string());
  CHECK(d.train.frames == 148);
  CHECK(d.train.windows == 2 * 2 * 5);
  CHECK(d.val.windows == 1);
  CHECK(d.train.features.size() == static_cast<size_t>(d.train.windows * 148 * 263));
  CHECK(d.train.imu_noisy.size() == d.train.imu.size());
  CHECK(d.descriptions.size() == 2);
  CHECK(d.clips.size() == 3);
  CHECK(d.manifest_sha256.size() == 64);
  int mirrored = 0;
  for (bool b : d.train.mirrored) mirrored += b;
  CHECK(mirrored == 10);
  for (float s : d.std) CHECK(s > 0.f);
  // Every window starts at the origin facing +Z with the floor at 0.
  for (int64_t w = 0; w < d.train.windows; ++w) {
    const float* J = d.train.window_joints(w);
    CHECK(std::abs(J[0]) < 1e-5);
    CHECK(std::abs(J[2]) < 1e-5);
    float min_y = 1e9f;
    for (int k = 0; k < 148 * 22; ++k) min_y = std::min(min_y, J[3 * k + 1]);
    CHECK(min_y >= -1e-5f);
  }
  // IMU rotations are proper rotations; the clean and noisy copies differ.
  const float* I = d.train.window_imu(0, false);
  Mat3 R;
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) R(r, c) = I[3 + 3 * r + c];
  CHECK(std::abs(R.determinant() - 1) < 1e-4);
  double diff = 0;
  for (size_t i = 0; i < d.train.imu.size(); ++i) diff += std::abs(d.train.imu[i] - d.train.imu_noisy[i]);
  CHECK(diff > 0);
  const auto report = dataset::inspect_dataset(d);
  CHECK(report["problems"].empty());
  CHECK(report["splits"]["train"]["windows"] == 20);
  CHECK(dataset::format_inspection(report).find("no problems") != std::string::npos);
  CHECK(report["splits"]["train"]["max_imu_acc_mps2"].get<double>() > 0);
  {
    // A jump in the source (8000 m/s^2 of synthetic acceleration at one frame) is a problem of its clip.
    auto spiky = d;
    spiky.train.imu[0] = 8000.0f;
    const auto r = dataset::inspect_dataset(spiky);
    REQUIRE(r["problems"].size() == 1);
    CHECK_THAT(r["problems"][0].get<std::string>(), Catch::Contains("IMU acceleration 8000"));
    CHECK_THAT(r["problems"][0].get<std::string>(), Catch::Contains(d.clips[d.train.clip_id[0]].source));
  }

  // Corrupt copies are refused, naming the file and the field, before anything indexes with a bad id.
  using nlohmann::json;
  const auto bad = test::temp_dir("build_bad");
  auto load_edited = [&](const std::string& file, const std::function<void(json&)>& edit) {
    std::filesystem::remove_all(bad);
    std::filesystem::copy(out, bad, std::filesystem::copy_options::recursive);
    json j = json::parse(test::read_text(bad / file));
    edit(j);
    std::ofstream(bad / file) << j.dump();
    dataset::load_dataset(bad.string(), false);
  };
  CHECK_THROWS_WITH(load_edited("manifest.json", [](json& m) { m["clips"][0]["description"] = 100000; }),
                    Catch::Contains("manifest.json") && Catch::Contains("clips[0].description = 100000"));
  CHECK_THROWS_WITH(load_edited("manifest.json", [](json& m) { m["stats"]["std"][5] = 0.0; }),
                    Catch::Contains("manifest.json") && Catch::Contains("stats: entry 5"));
  CHECK_THROWS_WITH(load_edited("val/windows.json", [](json& w) { w["clip"][0] = 99; }),
                    Catch::Contains("windows.json") && Catch::Contains("clip[0] = 99"));
  CHECK_THROWS_WITH(load_edited("train/windows.json", [](json& w) { w["start"].erase(0); }),
                    Catch::Contains("windows.json") && Catch::Contains("an array holds 19 entries"));
  CHECK_THROWS_WITH(load_edited("train/windows.json", [](json& w) { w["subject"] = 3; }),
                    Catch::Contains("train/windows.json"));
  std::ofstream(bad / "train/windows.json") << "{\"clip\": [1, 2";
  CHECK_THROWS_WITH(dataset::load_dataset(bad.string(), false), Catch::Contains("train/windows.json"));
  CHECK_THROWS_WITH(load_edited("manifest.json", [](json& m) { m["version"] = 100000; }),
                    Catch::Contains("manifest.json") && Catch::Contains("version 100000, this build reads version 1"));
  CHECK_THROWS_WITH(load_edited("manifest.json", [](json& m) { m["feature_dim"] = 29; }),
                    Catch::Contains("manifest.json") && Catch::Contains("feature_dim 29"));
  CHECK_THROWS_WITH(load_edited("manifest.json", [](json& m) { m["fps"] = -1; }),
                    Catch::Contains("manifest.json") && Catch::Contains("fps -1"));
  CHECK_THROWS_WITH(load_edited("manifest.json", [](json& m) { m["frames_per_window"] = true; }),
                    Catch::Contains("manifest.json") && Catch::Contains("frames_per_window"));
  // A NaN in a tensor file is damage, named with its file and index rather than turning metrics into NaN.
  std::filesystem::remove_all(bad);
  std::filesystem::copy(out, bad, std::filesystem::copy_options::recursive);
  {
    std::fstream f(bad / "val/joints.f32", std::ios::in | std::ios::out | std::ios::binary);
    const float nan = std::numeric_limits<float>::quiet_NaN();
    f.seekp(4 * 1234);
    f.write(reinterpret_cast<const char*>(&nan), 4);
  }
  CHECK_NOTHROW(dataset::load_dataset(bad.string(), false));
  CHECK_THROWS_WITH(dataset::load_dataset(bad.string()),
                    Catch::Contains("val/joints.f32") && Catch::Contains("value 1234 is NaN"));
}

TEST_CASE("a clip rotated by any heading gives the same normalised window", "[dataset]") {
  const auto dir = test::temp_dir("heading_src");
  touch(dir / "cmu/64/64.asf");
  touch(dir / "cmu/64/64_01.amc");
  std::vector<dataset::Dataset> built;
  for (double heading : {0.0, 1.3, -2.7, 3.1}) {
    const auto out = test::temp_dir("heading_out_" + std::to_string(built.size()));
    auto loader = [heading](const dataset::SourceFile&) {
      dataset::LoadedClip c;
      c.motion = synthetic_motion(720, 120.0, heading);
      c.description = "walk";
      return c;
    };
    auto o = small_options(out, {dir.string()});
    o.noise = false;
    o.mirror = false;
    dataset::build_dataset(o, loader);
    built.push_back(dataset::load_dataset(out.string()));
  }
  const auto& a = built[0].train;
  REQUIRE(a.windows > 0);
  for (size_t k = 1; k < built.size(); ++k) {
    const auto& b = built[k].train;
    REQUIRE(b.windows == a.windows);
    double fmax = 0, jmax = 0, imax = 0;
    for (size_t i = 0; i < a.features.size(); ++i)
      fmax = std::max(fmax, double(std::abs(a.features[i] - b.features[i])));
    for (size_t i = 0; i < a.joints.size(); ++i) jmax = std::max(jmax, double(std::abs(a.joints[i] - b.joints[i])));
    for (size_t i = 0; i < a.imu.size(); ++i) imax = std::max(imax, double(std::abs(a.imu[i] - b.imu[i])));
    INFO("heading case " << k);
    CHECK(fmax < 1e-4);
    CHECK(jmax < 1e-5);
    CHECK(imax < 1e-3);
  }
}

TEST_CASE("a failing clip is reported and skipped, the build goes on", "[dataset]") {
  const auto dir = test::temp_dir("fail_src");
  touch(dir / "cmu/64/64.asf");
  touch(dir / "cmu/64/64_01.amc");
  touch(dir / "cmu/64/64_02.amc");
  const auto out = test::temp_dir("fail_out");
  auto loader = [](const dataset::SourceFile& f) {
    if (f.path.find("64_02") != std::string::npos) throw std::runtime_error(f.path + ":12: bad number");
    dataset::LoadedClip c;
    c.motion = synthetic_motion(720, 120.0, 0.0);
    c.description = "walk";
    return c;
  };
  const auto sum = dataset::build_dataset(small_options(out, {dir.string()}), loader);
  CHECK(sum.clips == 1);
  CHECK(sum.clips_failed == 1);
  bool named = false;
  for (const auto& n : sum.notes) named |= n.find("64_02.amc:12: bad number") != std::string::npos;
  CHECK(named);
}

TEST_CASE("windows with a non-finite value are left out, counted per clip and named in the notes", "[dataset]") {
  const auto dir = test::temp_dir("nan_src");
  touch(dir / "cmu/64/64.asf");
  touch(dir / "cmu/64/64_01.amc");
  touch(dir / "cmu/64/64_02.amc");
  const auto out = test::temp_dir("nan_out");
  auto loader = [](const dataset::SourceFile& f) {
    dataset::LoadedClip c;
    c.motion = synthetic_motion(1200, 120.0, 0.0);  // 300 frames at 30 fps: 8 windows of 150 at stride 20
    c.description = "walk";
    // A NaN knee near the end of the second clip (a bad number in its source): only the windows over it go.
    if (f.path.find("64_02") != std::string::npos) {
      for (int t = 1120; t < 1124; ++t) {
        c.motion.joints.at(t, core::kLKnee) = Vec3::Constant(std::nan(""));
        c.motion.rot(t, core::kLKnee) = Mat3::Constant(std::nan(""));
      }
    }
    return c;
  };
  std::vector<std::string> lines;
  const auto sum = dataset::build_dataset(small_options(out, {dir.string()}), loader,
                                          [&](const std::string& l) { lines.push_back(l); });
  CHECK(sum.clips == 2);
  REQUIRE(sum.windows_dropped > 0);
  bool noted = false;
  for (const auto& n : sum.notes)
    noted |= n.find("64_02.amc: " + std::to_string(sum.windows_dropped) + " window(s) dropped: non-finite values in") !=
                 std::string::npos &&
             n.find("source motion") != std::string::npos;
  CHECK(noted);
  bool printed = false;
  for (const auto& l : lines) printed |= l.find("note: ") == 0 && l.find("64_02.amc") != std::string::npos;
  CHECK(printed);
  const auto manifest = nlohmann::json::parse(std::ifstream(out / "manifest.json"));
  CHECK(manifest["build"]["windows_dropped"] == sum.windows_dropped);
  long kept_02 = 0, kept_01 = 0;
  for (const auto& c : manifest["clips"]) {
    const bool second = c["source"].get<std::string>().find("64_02") != std::string::npos;
    (second ? kept_02 : kept_01) = c["windows"].get<long>();
    CHECK(c.contains("windows_dropped") == second);
  }
  CHECK(kept_02 > 0);                               // the windows before the NaN are kept...
  CHECK(kept_02 + sum.windows_dropped == kept_01);  // ...and only the ones over it dropped
  const auto ds = dataset::load_dataset(out.string());
  auto finite = [](const std::vector<float>& v) {
    return std::all_of(v.begin(), v.end(), [](float x) { return std::isfinite(x); });
  };
  for (const auto* split : {&ds.train, &ds.val}) {
    CHECK(finite(split->features));
    CHECK(finite(split->joints));
    CHECK(finite(split->imu));
    CHECK(finite(split->imu_noisy));
  }
  CHECK(std::all_of(ds.std.begin(), ds.std.end(), [](float x) { return std::isfinite(x) && x > 0; }));
}

TEST_CASE("speed copies replay training clips slower or faster; evaluation clips stay as recorded", "[dataset]") {
  const auto dir = test::temp_dir("speed_src");
  touch(dir / "cmu/64/64.asf");
  touch(dir / "cmu/64/64_01.amc");
  touch(dir / "cmu/07/07.asf");
  touch(dir / "cmu/07/07_01.amc");
  auto loader = [](const dataset::SourceFile&) {
    dataset::LoadedClip c;
    c.motion = synthetic_motion(960, 120.0, 0.4);  // 8 s -> 240 frames at 30 fps
    c.description = "walk";
    return c;
  };
  auto options = [&](const std::filesystem::path& out, std::vector<double> speeds) {
    auto o = small_options(out, {dir.string()});
    o.mirror = false;
    o.noise = false;
    o.speeds = std::move(speeds);
    return o;
  };
  const auto out1 = test::temp_dir("speed_out1");
  const auto out2 = test::temp_dir("speed_out2");
  dataset::build_dataset(options(out1, {1.0}), loader);
  dataset::build_dataset(options(out2, {1.0, 0.5}), loader);
  const auto plain = dataset::load_dataset(out1.string());
  const auto d = dataset::load_dataset(out2.string());
  // Speed 1: 240 frames, 5 windows of 150 every 20. Speed 0.5: the same motion over 16 s, 480 frames, 17 windows.
  REQUIRE(plain.train.windows == 5);
  REQUIRE(d.train.windows == 5 + 17);
  CHECK(d.val.windows == plain.val.windows);  // never augmented
  for (double s : d.val.speed) CHECK(s == 1.0);
  int slow = 0;
  for (double s : d.train.speed) slow += s == 0.5;
  CHECK(slow == 17);
  // The as-recorded copies are bit-identical to a build without speed copies.
  const size_t n1 = plain.train.features.size();
  CHECK(std::equal(plain.train.features.begin(), plain.train.features.end(), d.train.features.begin()));
  CHECK(std::equal(plain.train.imu.begin(), plain.train.imu.end(), d.train.imu.begin()));
  // Half the speed: window w of the slow copy starting at frame 2k shows the pose the recorded one shows at k,
  // and the free accelerations are a quarter (second derivative in time).
  auto window_of = [&](const dataset::Dataset& ds, double speed, int start) -> int64_t {
    for (int64_t w = 0; w < ds.train.windows; ++w)
      if (ds.train.speed[w] == speed && ds.train.start[w] == start) return w;
    return -1;
  };
  const int64_t w1 = window_of(d, 1.0, 0), w05 = window_of(d, 0.5, 0);
  REQUIRE(w1 >= 0);
  REQUIRE(w05 >= 0);
  const float* J1 = d.train.window_joints(w1);
  const float* J05 = d.train.window_joints(w05);
  double pose_err = 0;
  for (int t = 0; t < 70; ++t)
    for (int k = 0; k < 22 * 3; ++k)
      pose_err = std::max<double>(pose_err, std::abs(J1[t * 66 + k] - J05[2 * t * 66 + k]));
  CHECK(pose_err < 0.01);
  double a1 = 0, a05 = 0;
  const float* I1 = d.train.window_imu(w1, false);
  const float* I05 = d.train.window_imu(w05, false);
  for (int t = 0; t < 70; ++t)
    for (int l = 0; l < dataset::kImuLocations; ++l)
      for (int i = 0; i < 3; ++i) {
        a1 += std::pow(I1[(t * dataset::kImuLocations + l) * dataset::kImuValues + i], 2);
        a05 += std::pow(I05[(2 * t * dataset::kImuLocations + l) * dataset::kImuValues + i], 2);
      }
  CHECK(std::sqrt(a05 / a1) == Approx(0.25).margin(0.03));
  CHECK(n1 < d.train.features.size());

  auto bad = options(test::temp_dir("speed_bad"), {});
  CHECK_THROWS_WITH(dataset::build_dataset(bad, loader), Catch::Contains("--speeds"));
}
