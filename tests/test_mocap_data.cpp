// The importers and retargeting on every shared motion file: import, rigidity, golden FK, cross-format
// agreement, rotation/position agreement, facing, and frame rates checked against gravity.
#include <catch2/catch.hpp>
#include <nlohmann/json.hpp>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <map>

#include "pipeline/core/skeleton.h"
#include "pipeline/mocap/mocap.h"
#include "pipeline/mocap/retarget.h"
#include "tests/test_support.h"

using namespace ego4o;
using core::Mat3;
using core::Vec3;
namespace fs = std::filesystem;

namespace {

constexpr double kDeg = 180.0 / M_PI;

std::vector<std::string> motion_files(const std::string& root) {
  std::vector<std::string> out;
  for (const char* sub : {"cmu-amc", "hdm05-amc", "bvh", "cmu-expmap"}) {
    const fs::path dir = fs::path(root) / sub;
    if (!fs::is_directory(dir)) continue;
    for (const auto& e : fs::recursive_directory_iterator(dir)) {
      const auto ext = e.path().extension();
      const bool expmap = std::string(sub) == "cmu-expmap" && ext == ".txt";
      if (e.is_regular_file() && (ext == ".amc" || ext == ".bvh" || expmap)) out.push_back(e.path().string());
    }
  }
  std::sort(out.begin(), out.end());
  return out;
}

double angle_deg(const Vec3& a, const Vec3& b) { return std::atan2(a.cross(b).norm(), a.dot(b)) * kDeg; }

// Largest change of any SMPL bone's length over the clip, metres.
double max_bone_length_range(const core::SmplMotion& m) {
  double worst = 0;
  for (int c = 1; c < core::kBodyJoints; ++c) {
    const int p = core::kSmplParents[c];
    double lo = 1e300, hi = 0;
    for (int t = 0; t < m.frames(); ++t) {
      const double l = (m.joints.at(t, c) - m.joints.at(t, p)).norm();
      lo = std::min(lo, l);
      hi = std::max(hi, l);
    }
    worst = std::max(worst, hi - lo);
  }
  return worst;
}

// Pose of the source's zero-motion (rest) frame, as a one-frame source.
mocap::SourceMotion rest_pose_of(const mocap::SourceMotion& s) {
  mocap::SourceMotion r = s;
  r.p_world_m = core::JointSeq(1, s.joints());
  r.R_world_joint.assign(s.joints(), Mat3::Identity());
  for (int j = 0; j < s.joints(); ++j) {
    r.p_world_m.at(0, j) = (s.parents[j] < 0 ? Vec3::Zero() : r.p_world_m.at(0, s.parents[j])) + s.rest_offset_m[j];
  }
  return r;
}

struct PairStats {
  double root_m = 0, pelvis_R = 0, thigh_R = 0, thigh_dir = 0, shin_dir = 0, upper_arm_dir = 0, forearm_dir = 0,
         head_R = 0, forearm_axis = 0;
};

// a(t + shift) against b(t): mean over frames and over both sides.
PairStats compare(const core::SmplMotion& a, const core::SmplMotion& b, int shift, int max_frames = 1 << 30) {
  PairStats s;
  const int T = std::min({a.frames() - shift, b.frames(), max_frames});
  auto dir = [](const core::SmplMotion& m, int t, int c) {
    return Vec3(m.joints.at(t, c) - m.joints.at(t, core::kSmplParents[c]));
  };
  for (int t = 0; t < T; ++t) {
    const int ta = t + shift;
    s.root_m += (a.joints.at(ta, 0) - b.joints.at(t, 0)).norm();
    s.pelvis_R += core::rotation_angle_between(a.rot(ta, 0), b.rot(t, 0)) * kDeg;
    s.head_R += core::rotation_angle_between(a.rot(ta, core::kHead), b.rot(t, core::kHead)) * kDeg;
    for (int side = 0; side < 2; ++side) {
      const int hip = core::kLHip + side, knee = core::kLKnee + side, ankle = core::kLAnkle + side;
      const int elbow = core::kLElbow + side, wrist = core::kLWrist + side;
      s.thigh_R += core::rotation_angle_between(a.rot(ta, hip), b.rot(t, hip)) * kDeg / 2;
      s.thigh_dir += angle_deg(dir(a, ta, knee), dir(b, t, knee)) / 2;
      s.shin_dir += angle_deg(dir(a, ta, ankle), dir(b, t, ankle)) / 2;
      s.upper_arm_dir += angle_deg(dir(a, ta, elbow), dir(b, t, elbow)) / 2;
      s.forearm_dir += angle_deg(dir(a, ta, wrist), dir(b, t, wrist)) / 2;
      // The forearm axis as the rotations carry it (a twist about it does not change it).
      const Vec3 rest = core::kSmplRestOffsets[wrist];
      s.forearm_axis += angle_deg(a.rot(ta, elbow) * rest, b.rot(t, elbow) * rest) / 2;
    }
  }
  for (double* v : {&s.root_m, &s.pelvis_R, &s.thigh_R, &s.thigh_dir, &s.shin_dir, &s.upper_arm_dir, &s.forearm_dir,
                    &s.head_R, &s.forearm_axis}) {
    *v /= T;
  }
  return s;
}

core::SmplMotion load(const std::string& path) { return mocap::retarget(mocap::load_motion(path)); }

}  // namespace

TEST_CASE("every shared motion file imports and retargets to rigid SMPL-22 bones", "[mocap][data]") {
  const auto data = test::unpacked_data_or_skip();
  if (!data) return;
  const auto files = motion_files(*data);
  REQUIRE(files.size() >= 450);  // 331 AMC, 89 BVH, 38 exp-map
  std::map<std::string, int> per_map;
  std::map<std::string, double> worst_bone_mm, axis_err;  // per map
  std::map<std::string, int> axis_n;
  double seconds = 0;
  const auto t0 = std::chrono::steady_clock::now();
  for (const auto& f : files) {
    INFO(f);
    mocap::SourceMotion src;
    REQUIRE_NOTHROW(src = mocap::load_motion(f));
    CHECK(src.frames() > 0);
    CHECK(src.fps > 0);
    mocap::RetargetInfo info;
    core::SmplMotion m;
    REQUIRE_NOTHROW(m = mocap::retarget(src, &info));
    ++per_map[info.joint_map];
    seconds += m.frames() / m.fps;
    for (const auto& p : m.joints.p_m) REQUIRE(p.allFinite());
    // Floor at y = 0: the lowest ankle/foot joint over the clip.
    double lowest = 1e300;
    for (int t = 0; t < m.frames(); ++t) {
      for (int k : {core::kLAnkle, core::kRAnkle, core::kLFoot, core::kRFoot})
        lowest = std::min(lowest, m.joints.at(t, k).y());
    }
    CHECK(std::abs(lowest) < 1e-9);
    const double range = max_bone_length_range(m);
    CHECK(range < 1e-3);  // rigid within 1 mm
    worst_bone_mm[info.joint_map] = std::max(worst_bone_mm[info.joint_map], range * 1000);
    // Rotations agree with positions for the thighs, forearms and the neck->head bone.
    for (int c : {core::kLKnee, core::kRKnee, core::kLWrist, core::kRWrist, core::kHead}) {
      const auto e = mocap::bone_axis_error(m, c);
      CHECK(e.max_deg < 1.0);  // HDM05 lwrist twist axes are a little off the bone: the hand swings up to 0.8 deg
      axis_err[info.joint_map] += e.mean_deg;
      ++axis_n[info.joint_map];
    }
  }
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  for (const auto& [name, n] : per_map) {
    WARN(name << ": " << n << " files, bones rigid within " << worst_bone_mm[name] << " mm, thigh/forearm/head "
              << "axis error " << axis_err[name] / axis_n[name] << " deg (mean)");
  }
  WARN(files.size() << " files, " << seconds / 60 << " min of motion, imported and retargeted in " << wall << " s");
  CHECK(per_map["cmu-asf"] == 331);  // 44 CMU + 287 HDM05 AMC
  CHECK(per_map["cmu-bvh-daz"] == 60);
  CHECK(per_map["bandai-bvh"] == 25);
  CHECK(per_map["cmu-expmap"] == 38);
  CHECK(per_map["cmu-bvh-acclaim"] == 2);
  CHECK(per_map["cmu-bvh-max"] == 1);
  CHECK(per_map["smpl-bvh"] == 1);
  CHECK(seconds > 25 * 60);  // "about 31 minutes of motion"
}

TEST_CASE("exp-map forward kinematics matches the published golden positions", "[mocap][data]") {
  const auto data = test::unpacked_data_or_skip();
  if (!data) return;
  const auto m = mocap::load_motion(*data + "/cmu-expmap/cmu-expmap/cmu_mocap/test/walking/walking_1.txt");
  std::ifstream in(*data + "/cmu-expmap/fk-golden/walking_1.first10.json");
  const auto golden = nlohmann::json::parse(in);
  const auto& pos = golden.at("positions");
  REQUIRE(pos.size() == 10);
  double worst = 0;
  for (int t = 0; t < 10; ++t) {
    REQUIRE(pos[t].size() == static_cast<size_t>(m.joints()));
    for (int j = 0; j < m.joints(); ++j) {
      const Vec3 g(pos[t][j][0].get<double>(), pos[t][j][1].get<double>(), pos[t][j][2].get<double>());
      worst = std::max(worst, (m.p_world_m.at(t, j) / m.metres_per_unit - g).norm());
    }
  }
  CHECK(worst < 1e-5);  // ASF units; measured 2.9e-6 (the golden's own rounding)
}

TEST_CASE("the same trial in two formats agrees after retargeting", "[mocap][data]") {
  const auto data = test::unpacked_data_or_skip();
  if (!data) return;
  const std::string d = *data;
  SECTION("CMU 131_01: AMC vs the 3ds Max BVH (same skeleton, thorax and wrist bones folded)") {
    const auto amc = load(d + "/cmu-amc/cmu-amc-bulk/131/131_01.amc");
    const auto max = load(d + "/bvh/fixtures/cmu-max-131_01.bvh");
    REQUIRE(amc.frames() == max.frames());
    const auto s = compare(amc, max, 0);
    WARN("131_01 AMC vs Max: root " << s.root_m * 1000 << " mm, pelvis " << s.pelvis_R << " deg, thigh R " << s.thigh_R
                                    << ", forearm dir " << s.forearm_dir << ", forearm axis " << s.forearm_axis
                                    << ", head R " << s.head_R);
    CHECK(s.root_m < 1e-4);
    CHECK(s.pelvis_R < 0.05);
    CHECK(s.thigh_R < 0.05);
    CHECK(s.thigh_dir < 0.05);
    CHECK(s.shin_dir < 0.05);
    CHECK(s.upper_arm_dir < 0.05);
    CHECK(s.forearm_dir < 0.05);
    CHECK(s.forearm_axis < 0.05);  // rotations differ by pronation only: the Max file dropped lwrist's twist
    CHECK(s.head_R < 0.05);
    for (int t = 0; t < amc.frames(); t += 50) {
      for (int k : {core::kLHip, core::kRKnee, core::kLAnkle, core::kRFoot}) {
        CHECK((amc.joints.at(t, k) - max.joints.at(t, k)).norm() < 1e-3);
      }
    }
  }
  SECTION("CMU 07_03, 07_05, 09_06: AMC vs the Daz BVH (a generic skeleton; frame 0 a T-pose, 1-8 blended)") {
    for (const auto& [amc_path, bvh_path] : std::vector<std::pair<std::string, std::string>>{
             {"/cmu-amc/fixtures/07/07_03.amc", "/bvh/cmu-bvh-daz/07/07_03.bvh"},
             {"/cmu-amc/fixtures/07/07_05.amc", "/bvh/cmu-bvh-daz/07/07_05.bvh"},
             {"/cmu-amc/fixtures/09/09_06.amc", "/bvh/fixtures/cmu-daz-09_06.bvh"}}) {
      INFO(bvh_path);
      const auto src = mocap::load_motion(d + bvh_path);
      const auto amc = load(d + amc_path);
      mocap::RetargetInfo info;
      const auto daz = mocap::retarget(src, &info);
      CHECK(src.frames() == amc.frames() + 1);  // the added T-pose
      CHECK(info.dropped_frames == 9);
      REQUIRE(daz.frames() == amc.frames() - 8);
      const auto s = compare(amc, daz, 8);
      WARN(bvh_path << " vs AMC: root " << s.root_m * 1000 << " mm, pelvis " << s.pelvis_R << " deg, thigh R "
                    << s.thigh_R << ", thigh dir " << s.thigh_dir << ", shin dir " << s.shin_dir << ", upper arm dir "
                    << s.upper_arm_dir << ", forearm dir " << s.forearm_dir << ", head R " << s.head_R);
      CHECK(s.root_m < 0.15);
      CHECK(s.pelvis_R < 0.01);
      CHECK(s.thigh_R < 15.0);
      CHECK(s.thigh_dir < 15.0);
      CHECK(s.shin_dir < 10.0);
      CHECK(s.upper_arm_dir < 8.0);
      CHECK(s.forearm_dir < 25.0);  // the Daz forearm points 17 degrees forward of the elbow at rest
      CHECK(s.head_R < 20.0);
      // The first frames kept agree as well as the rest do (the blend out of the T-pose is gone).
      const auto first = compare(amc, daz, 8, 3);
      CHECK(first.upper_arm_dir < 8.0);
      CHECK(first.thigh_dir < 15.0);
    }
  }
}

TEST_CASE("rest poses face +Z with +X left, and walking goes where the pelvis faces", "[mocap][data]") {
  const auto data = test::unpacked_data_or_skip();
  if (!data) return;
  const std::string d = *data;
  for (const char* f :
       {"/cmu-amc/fixtures/07/07_03.amc", "/hdm05-amc/hdm05-amc/squat1Reps/HDM_bd_squat1Reps_001_120.amc",
        "/bvh/cmu-bvh-daz/07/07_03.bvh", "/bvh/fixtures/cmu-max-131_01.bvh", "/bvh/fixtures/smpl22-template-momask.bvh",
        "/bvh/cmu-bvh-daz/16/16_01.bvh", "/cmu-expmap/cmu-expmap/cmu_mocap/test/walking/walking_1.txt"}) {
    INFO(f);
    const auto rest = mocap::retarget(rest_pose_of(mocap::load_motion(d + f)));
    const auto p = [&](int k) { return rest.joints.at(0, k); };
    CHECK(p(core::kLHip).x() > p(core::kRHip).x());
    CHECK(p(core::kLShoulder).x() > p(core::kRShoulder).x());
    CHECK(p(core::kLFoot).z() > p(core::kLAnkle).z());  // toes forward
    CHECK(p(core::kHead).y() > p(core::kPelvis).y() + 0.3);
    // Standing in the rest pose the pelvis and the head are neutral.
    CHECK(core::rotation_angle_between(rest.rot(0, core::kPelvis), Mat3::Identity()) * kDeg < 3.0);
    CHECK(core::rotation_angle_between(rest.rot(0, core::kHead), Mat3::Identity()) * kDeg < 3.0);
  }
  // The SMPL template's rest is the SMPL T-pose itself: every bone is identity.
  const auto smpl = mocap::retarget(rest_pose_of(mocap::load_motion(d + "/bvh/fixtures/smpl22-template-momask.bvh")));
  for (int k = 0; k < core::kBodyJoints; ++k)
    CHECK(core::rotation_angle_between(smpl.rot(0, k), Mat3::Identity()) < 1e-5);

  // Walking: the horizontal velocity of the pelvis against its +Z axis.
  auto facing = [&](const std::string& f) {
    const auto m = load(d + f);
    const int step = std::max(1, static_cast<int>(m.fps / 4));
    double sum = 0;
    int n = 0;
    for (int t = 0; t + step < m.frames(); t += step) {
      Vec3 v = m.joints.at(t + step, 0) - m.joints.at(t, 0);
      v.y() = 0;
      if (v.norm() * m.fps / step < 0.5) continue;
      Vec3 fwd = m.rot(t, 0) * Vec3::UnitZ();
      fwd.y() = 0;
      sum += v.normalized().dot(fwd.normalized());
      ++n;
    }
    REQUIRE(n > 3);
    return sum / n;
  };
  for (const char* f :
       {"/cmu-amc/fixtures/07/07_03.amc", "/hdm05-amc/hdm05-amc/sneak2StepsLStart/HDM_bd_sneak2StepsLStart_001_120.amc",
        "/bvh/cmu-bvh-daz/07/07_03.bvh", "/bvh/bandai-namco-1/data/dataset-1_walk_normal_001.bvh",
        "/cmu-expmap/cmu-expmap/cmu_mocap/test/walking/walking_1.txt"}) {
    INFO(f);
    CHECK(facing(f) > 0.9);
  }
  CHECK(facing("/bvh/bandai-namco-1/data/dataset-1_walk-back_normal_001.bvh") < -0.9);
}

TEST_CASE("Bandai clips share one rig, so they share one rotation correction", "[mocap][data]") {
  const auto data = test::unpacked_data_or_skip();
  if (!data) return;
  // Q = R_src(driver)^T R_world_bone is fixed per clip by its neutral frame; with the rig's hinge and forward
  // axes pinning the twist it must not depend on what the arms or head do in that frame.
  const std::pair<int, const char*> joints[] = {{core::kPelvis, "Hips"},          {core::kLHip, "UpperLeg_L"},
                                                {core::kRKnee, "LowerLeg_R"},     {core::kHead, "Head"},
                                                {core::kLShoulder, "UpperArm_L"}, {core::kLElbow, "LowerArm_L"},
                                                {core::kRElbow, "LowerArm_R"}};
  std::vector<std::vector<Mat3>> Q(std::size(joints));
  int clips = 0;
  for (const auto& e : fs::directory_iterator(*data + "/bvh/bandai-namco-1/data")) {
    if (e.path().extension() != ".bvh") continue;
    const auto src = mocap::load_motion(e.path().string());
    const auto m = mocap::retarget(src);
    for (size_t i = 0; i < std::size(joints); ++i) {
      const int d = src.find_joint(joints[i].second);
      REQUIRE(d >= 0);
      Q[i].push_back(src.rot(m.frames() / 2, d).transpose() * m.rot(m.frames() / 2, joints[i].first));
    }
    ++clips;
  }
  REQUIRE(clips == 25);
  for (size_t i = 0; i < std::size(joints); ++i) {
    double worst = 0;
    for (const auto& q : Q[i]) worst = std::max(worst, core::rotation_angle_between(q, Q[i][0]) * kDeg);
    INFO(joints[i].second);
    CHECK(worst < 0.5);
  }
}

TEST_CASE("frame rates and units are right: free fall is 9.8 m/s^2", "[mocap][data]") {
  const auto data = test::unpacked_data_or_skip();
  if (!data) return;
  // Mean vertical acceleration of the pelvis while every foot joint is 8 cm above the floor.
  for (const char* f : {"/bvh/cmu-bvh-daz/16/16_01.bvh",  // Frame Time says 30 Hz; descriptions.tsv 120 Hz
                        "/bvh/cmu-bvh-daz/13/13_39.bvh", "/cmu-amc/fixtures/87/87_03.amc",  // 60 Hz AMC
                        "/cmu-expmap/cmu-expmap/cmu_mocap/test/jumping/jumping_1.txt",
                        "/hdm05-amc/hdm05-amc/hopBothLegs1hops/HDM_bd_hopBothLegs1hops_001_120.amc"}) {
    INFO(f);
    const auto m = load(*data + f);
    const double dt = 1.0 / m.fps;
    double sum = 0;
    int n = 0;
    for (int t = 1; t + 1 < m.frames(); ++t) {
      double low = 1e300;
      for (int k : {core::kLAnkle, core::kRAnkle, core::kLFoot, core::kRFoot}) {
        for (int u = t - 1; u <= t + 1; ++u) low = std::min(low, m.joints.at(u, k).y());
      }
      if (low < 0.08) continue;
      sum += (m.joints.at(t + 1, 0).y() - 2 * m.joints.at(t, 0).y() + m.joints.at(t - 1, 0).y()) / (dt * dt);
      ++n;
    }
    REQUIRE(n >= 15);
    const double g = sum / n;
    WARN(f << ": " << n << " airborne frames, pelvis " << g << " m/s^2 at " << m.fps << " Hz");
    CHECK(g < -8.5);
    CHECK(g > -11.0);
  }
}
