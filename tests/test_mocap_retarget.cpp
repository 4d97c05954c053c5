// Retargeting on a synthetic SMPL-22 BVH (T-pose identity, rotations passed through, floor) and resampling.
#include <catch2/catch.hpp>

#include <filesystem>
#include <fstream>
#include <functional>
#include <iomanip>
#include <map>
#include <sstream>

#include "pipeline/core/skeleton.h"
#include "pipeline/mocap/mocap.h"
#include "pipeline/mocap/retarget.h"
#include "tests/test_support.h"

using namespace ego4o;
using core::Mat3;
using core::Vec3;

namespace {

// The joint names of the MoMask SMPL-22 template (joint map "smpl-bvh"), in SMPL order.
const char* const kNames[core::kBodyJoints] = {
    "Hips",      "LeftUpLeg", "RightUpLeg",  "Spine",        "LeftLeg",  "RightLeg",     "Spine1",        "LeftFoot",
    "RightFoot", "Spine2",    "LeftToe",     "RightToe",     "Neck",     "LeftShoulder", "RightShoulder", "Head",
    "LeftArm",   "RightArm",  "LeftForeArm", "RightForeArm", "LeftHand", "RightHand"};

// A BVH of the SMPL neutral skeleton (metres) whose frames are given as per-joint "Z Y X" degrees, root first
// with its position.
std::string smpl_bvh(const std::vector<std::vector<double>>& frames) {
  std::ostringstream o;
  o << std::setprecision(12) << "HIERARCHY\n";
  std::function<void(int, int)> emit = [&](int j, int depth) {
    const std::string pad(2 * depth, ' ');
    o << pad << (j == 0 ? "ROOT " : "JOINT ") << kNames[j] << "\n" << pad << "{\n";
    const Vec3& off = core::kSmplRestOffsets[j];
    o << pad << "  OFFSET " << off.x() << " " << off.y() << " " << off.z() << "\n";
    o << pad << "  CHANNELS " << (j == 0 ? "6 Xposition Yposition Zposition " : "3 ")
      << "Zrotation Yrotation Xrotation\n";
    bool leaf = true;
    for (int c = j + 1; c < core::kBodyJoints; ++c) {
      if (core::kSmplParents[c] == j) {
        emit(c, depth + 1);
        leaf = false;
      }
    }
    if (leaf) o << pad << "  End Site\n" << pad << "  {\n" << pad << "    OFFSET 0 0 0\n" << pad << "  }\n";
    o << pad << "}\n";
  };
  emit(0, 0);
  o << "MOTION\nFrames: " << frames.size() << "\nFrame Time: 0.0166667\n";
  for (const auto& f : frames) {
    for (size_t i = 0; i < f.size(); ++i) o << (i ? " " : "") << f[i];
    o << "\n";
  }
  return o.str();
}

// Values of one frame: channels in file (depth-first) order, which is not SMPL order.
std::vector<double> frame(const Vec3& root_m, const std::map<int, Vec3>& zyx_deg) {
  std::vector<int> order;
  std::function<void(int)> dfs = [&](int j) {
    order.push_back(j);
    for (int c = j + 1; c < core::kBodyJoints; ++c) {
      if (core::kSmplParents[c] == j) dfs(c);
    }
  };
  dfs(0);
  std::vector<double> v = {root_m.x(), root_m.y(), root_m.z()};
  for (int j : order) {
    const auto it = zyx_deg.find(j);
    const Vec3 a = it == zyx_deg.end() ? Vec3::Zero() : it->second;
    v.insert(v.end(), {a.x(), a.y(), a.z()});
  }
  return v;
}

}  // namespace

TEST_CASE("retargeting an SMPL-22 BVH: T-pose is identity, rotations pass through", "[mocap][retarget]") {
  const auto dir = test::temp_dir("mocap_retarget_smpl");
  const Vec3 root(0.3, 0.95, -0.2);
  {
    std::ofstream(dir / "smpl.bvh") << smpl_bvh({frame(root, {}),                                   // T-pose
                                                 frame(root, {{core::kLElbow, Vec3(0, 90, 0)}}),    // left elbow bent
                                                 frame(root, {{core::kPelvis, Vec3(0, 90, 0)}})});  // turned left
  }
  const auto src = mocap::load_bvh((dir / "smpl.bvh").string());
  CHECK(src.metres_per_unit == 1.0);
  CHECK(mocap::find_joint_map(src) == "smpl-bvh");
  mocap::RetargetInfo info;
  const auto m = mocap::retarget(src, &info);
  CHECK(info.joint_map == "smpl-bvh");
  CHECK(info.dropped_frames == 0);
  REQUIRE(m.frames() == 3);
  CHECK(m.fps == Approx(60.0).epsilon(1e-4));
  const Mat3 Ry90 = core::rot_y(M_PI / 2);
  for (int k = 0; k < core::kBodyJoints; ++k) {
    INFO("joint " << k);
    CHECK(core::rotation_angle_between(m.rot(0, k), Mat3::Identity()) < 1e-6);
    const bool forearm = k == core::kLElbow || k == core::kLWrist;
    CHECK(core::rotation_angle_between(m.rot(1, k), forearm ? Ry90 : Mat3::Identity()) < 1e-6);
    CHECK(core::rotation_angle_between(m.rot(2, k), Ry90) < 1e-6);
  }
  // Positions: the SMPL rest pose with the lowest foot joint on the floor, moved to the root channel.
  const auto rest = core::smpl_rest_positions(core::kBodyJoints);
  for (int k = 0; k < core::kBodyJoints; ++k) {
    const Vec3 d = (m.joints.at(0, k) - m.joints.at(0, 0)) - (rest[k] - rest[0]);
    CHECK(d.norm() < 1e-6);
  }
  CHECK(m.joints.at(0, 0).y() == Approx(rest[0].y()).margin(1e-6));
  for (int c = 1; c < core::kBodyJoints; ++c) CHECK(mocap::bone_axis_error(m, c).max_deg < 1e-4);
  // The bent elbow swings the forearm from +X to -Z (Ry(90) x = -z).
  const Vec3 fore = (m.joints.at(1, core::kLWrist) - m.joints.at(1, core::kLElbow)).normalized();
  CHECK(fore.z() < -0.99);
}

TEST_CASE("retarget refuses skeletons it has no joint map for", "[mocap][retarget]") {
  const auto src = mocap::load_bvh(std::string(EGO4O_SOURCE_DIR) + "/tests/fixtures/mocap/tiny_cm.bvh");
  CHECK(mocap::find_joint_map(src).empty());
  CHECK_THROWS_WITH(mocap::retarget(src), Catch::Matchers::Contains("no SMPL joint map"));
}

TEST_CASE("resample interpolates positions linearly and rotations by slerp", "[mocap][resample]") {
  core::SmplMotion m;
  m.fps = 60.0;
  m.joints = core::JointSeq(5, core::kBodyJoints);
  m.R_world_bone.resize(5 * core::kBodyJoints);
  for (int t = 0; t < 5; ++t) {
    for (int k = 0; k < core::kBodyJoints; ++k) {
      m.joints.at(t, k) = Vec3(t, k, 0);
      m.rot(t, k) = core::rot_z(t * 10.0 * M_PI / 180.0);
    }
  }
  const auto same = mocap::resample(m, 60.0);
  CHECK(same.frames() == 5);
  CHECK(same.joints.p_m == m.joints.p_m);

  const auto half = mocap::resample(m, 30.0);
  REQUIRE(half.frames() == 3);
  CHECK(half.fps == 30.0);
  CHECK(half.joints.at(2, 3).isApprox(Vec3(4, 3, 0)));

  const auto r40 = mocap::resample(m, 40.0);  // 1/15 s of motion: t = 0, 0.025, 0.05 s = frames 0, 1.5, 3
  REQUIRE(r40.frames() == 3);
  CHECK(r40.joints.at(1, 0).isApprox(Vec3(1.5, 0, 0)));
  CHECK(core::rotation_angle_between(r40.rot(1, 5), core::rot_z(15.0 * M_PI / 180.0)) < 1e-9);
  CHECK(core::rotation_angle_between(r40.rot(2, 5), core::rot_z(30.0 * M_PI / 180.0)) < 1e-9);

  const auto up = mocap::resample(m, 120.0);
  CHECK(up.frames() == 9);
  CHECK(up.joints.at(8, 0).isApprox(Vec3(4, 0, 0)));
  CHECK_THROWS(mocap::resample(m, 0.0));
}
