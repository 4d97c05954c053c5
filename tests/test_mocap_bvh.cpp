// BVH importer on hand-written fixtures: channel order, position channels, unit rule, frame rate, errors.
#include <catch2/catch.hpp>

#include <filesystem>
#include <fstream>
#include <functional>

#include "pipeline/mocap/mocap.h"
#include "tests/test_support.h"

using namespace ego4o;
using Catch::Matchers::Contains;
using core::Vec3;

namespace {

const std::string kFix = std::string(EGO4O_SOURCE_DIR) + "/tests/fixtures/mocap/";

std::string slurp(const std::string& p) {
  std::ifstream in(p, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

void spit(const std::filesystem::path& p, const std::string& s) { std::ofstream(p, std::ios::binary) << s; }

std::string replace(std::string s, const std::string& from, const std::string& to) {
  const auto at = s.find(from);
  REQUIRE(at != std::string::npos);
  return s.replace(at, from.size(), to);
}

std::string parse_error(const std::function<void()>& f) {
  try {
    f();
  } catch (const mocap::ParseError& e) {
    return e.what();
  }
  return "";
}

}  // namespace

TEST_CASE("BVH forward kinematics composes channels in file order", "[mocap][bvh]") {
  const auto m = mocap::load_bvh(kFix + "tiny_cm.bvh");
  REQUIRE(m.frames() == 2);
  CHECK(m.fps == Approx(30.0).epsilon(1e-5));
  CHECK(m.metres_per_unit == 0.01);
  REQUIRE(m.joint_names == std::vector<std::string>{"Hips", "LeftUpLeg", "LeftLeg", "LeftLeg_end"});
  CHECK(m.rest_offset_m[1].isApprox(Vec3(0.1, 0, 0)));
  // Frame 0: rest; the root's position channels replace its OFFSET.
  CHECK((m.p_world_m.at(0, 0) - Vec3(0, 0.9, 0)).norm() < 1e-12);
  CHECK((m.p_world_m.at(0, 3) - Vec3(0.1, 0.0, 0)).norm() < 1e-12);
  // Frame 1 (by hand): root at (5, 90, 0) cm turned Yrotation 90; LeftUpLeg "Zrotation Xrotation Yrotation"
  // = (90, 90, 0) is Rz(90) * Rx(90): the shin (0, -45, 0) goes to (0, 0, -45), then the root's yaw to -X.
  // The other product, Rx(90) * Rz(90), would send it to +X.
  CHECK((m.p_world_m.at(1, 0) - Vec3(0.05, 0.9, 0)).norm() < 1e-12);
  CHECK((m.p_world_m.at(1, 1) - Vec3(0.05, 0.9, -0.1)).norm() < 1e-12);
  CHECK((m.p_world_m.at(1, 2) - Vec3(-0.40, 0.9, -0.1)).norm() < 1e-12);
  CHECK((m.p_world_m.at(1, 3) - Vec3(-0.85, 0.9, -0.1)).norm() < 1e-12);
  CHECK(m.rot(1, 1).isApprox(
      core::euler_to_matrix("ZXY", Vec3(0, 0, M_PI / 2)) * core::euler_to_matrix("ZXY", Vec3(M_PI / 2, M_PI / 2, 0)),
      1e-12));
}

TEST_CASE("BVH position channels on any joint, 6 channels a joint (Bandai style)", "[mocap][bvh]") {
  const auto dir = test::temp_dir("mocap_bvh_pos");
  std::string s = slurp(kFix + "tiny_cm.bvh");
  s = replace(s, "    CHANNELS 3 Zrotation Xrotation Yrotation\n    JOINT LeftLeg",
              "    CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n    JOINT LeftLeg");
  s = replace(s, "0 90 0 0 0 0 0 0 0 0 0 0", "0 90 0 0 0 0 10 0 0 0 0 0 0 0 0");
  s = replace(s, "5 90 0 0 0 90 90 90 0 0 0 0", "0 90 0 0 0 0 20 0 0 0 0 0 0 0 0");
  spit(dir / "pos.bvh", s);
  const auto m = mocap::load_bvh((dir / "pos.bvh").string());
  CHECK((m.p_world_m.at(0, 1) - Vec3(0.1, 0.9, 0)).norm() < 1e-12);
  CHECK((m.p_world_m.at(1, 1) - Vec3(0.2, 0.9, 0)).norm() < 1e-12);  // the channel, not the OFFSET
}

TEST_CASE("BVH unit rule: the longest rest chain against a human's", "[mocap][bvh]") {
  const std::vector<int> parents = {-1, 0, 1, 2};
  auto guess = [&](double chain_m, double unit_m) {
    const double per = chain_m / 3.0 / unit_m;
    return mocap::detect_bvh_unit(parents, {Vec3::Zero(), Vec3(0, per, 0), Vec3(per, 0, 0), Vec3(per, 0, 0)});
  };
  // Every candidate is right for chains of 0.81-1.79 m (the windows of inch and Acclaim units, whose ratio is
  // 2.2, are the tightest); m, cm and mm also for a floor-rooted 1.9 m chain (Bandai's).
  for (double chain : {0.85, 1.2, 1.75}) {
    CHECK(guess(chain, 1.0).metres_per_unit == 1.0);
    CHECK(guess(chain, 0.01).metres_per_unit == 0.01);
    CHECK(guess(chain, 0.001).metres_per_unit == 0.001);
    CHECK(guess(chain, 0.0254).metres_per_unit == 0.0254);
    CHECK(guess(chain, 0.0254 / 0.45).metres_per_unit == Approx(0.0254 / 0.45));
  }
  for (double unit : {1.0, 0.01, 0.001}) CHECK(guess(1.95, unit).metres_per_unit == unit);
  CHECK(guess(1.95, 0.0254 / 0.45).metres_per_unit == 0.0254);  // beyond the window: the rule has limits
  CHECK(guess(1.2, 0.01).chain_length_units == Approx(120.0));
  // The caller can force a unit.
  CHECK(mocap::load_bvh(kFix + "tiny_cm.bvh", 0, 0.0254).metres_per_unit == 0.0254);
}

TEST_CASE("BVH frame rate: Frame Time, descriptions.tsv when it disagrees, or the caller", "[mocap][bvh]") {
  const auto dir = test::temp_dir("mocap_bvh_fps");
  spit(dir / "clip.bvh", slurp(kFix + "tiny_cm.bvh"));
  CHECK(mocap::load_bvh((dir / "clip.bvh").string()).fps == Approx(30.0).epsilon(1e-5));
  CHECK(mocap::load_bvh((dir / "clip.bvh").string(), 100.0).fps == 100.0);
  spit(dir / "descriptions.tsv", "# stem\tfps\tdescription\ttext\nclip\t120\tjump\t\n");
  CHECK(mocap::load_bvh((dir / "clip.bvh").string()).fps == 120.0);  // CMU 16_01: Frame Time 1/30, really 120 Hz
  CHECK(mocap::load_motion((dir / "clip.bvh").string()).fps == 120.0);
}

TEST_CASE("malformed BVH give errors that name the file and line", "[mocap][bvh]") {
  const auto dir = test::temp_dir("mocap_bvh_bad");
  const std::string s = slurp(kFix + "tiny_cm.bvh");
  auto bad = [&](const std::string& name, const std::string& text) {
    spit(dir / name, text);
    return parse_error([&] { mocap::load_bvh((dir / name).string(), 30.0); });
  };
  CHECK_THAT(bad("nomotion.bvh", s.substr(0, s.find("MOTION"))), Contains("nomotion.bvh:") && Contains("MOTION"));
  CHECK_THAT(bad("count.bvh", replace(s, "CHANNELS 3 Zrotation Xrotation Yrotation\n    JOINT",
                                      "CHANNELS 4 Zrotation Xrotation Yrotation\n    JOINT")),
             Contains("count.bvh:9:") && Contains("CHANNELS says 4"));
  CHECK_THAT(bad("chan.bvh",
                 replace(s, "Zrotation Xrotation Yrotation\n    JOINT", "Zrotation Xrotation Wrotation\n    JOINT")),
             Contains("chan.bvh:9:") && Contains("Wrotation"));
  CHECK_THAT(bad("values.bvh", replace(s, "5 90 0 0 0 90 90 90 0 0 0 0", "5 90 0 0 0 90 90 90 0 0 0")),
             Contains("values.bvh:25:") && Contains("11 values"));
  CHECK_THAT(bad("num.bvh", replace(s, "5 90 0 0 0 90 90", "5 90 0 0 0 9O 90")),
             Contains("num.bvh:25:") && Contains("9O"));
  CHECK_THAT(bad("offset.bvh", replace(s, "OFFSET 10 0 0", "OFFSET 10 0")),
             Contains("offset.bvh:8:") && Contains("OFFSET"));
  CHECK_THAT(bad("trunc.bvh", s.substr(0, s.rfind("5 90"))), Contains("trunc.bvh:") && Contains("truncated"));
  CHECK_THAT(bad("brace.bvh", replace(s, "      }\n    }\n", "      }\n")),
             Contains("brace.bvh:") && Contains("MOTION"));
  CHECK_THAT(bad("head.bvh",
                 "HIERARCHY\nROOT Hips\n{\n  OFFSET 0 0 0\n  CHANNELS 6 Xposition Yposition Zposition"
                 " Zrotation Xrotation Yrotation\n}\nMOTION\nFrames: 1\nFrame Tim: 0.1\n0 0 0 0 0 0\n"),
             Contains("head.bvh:9:") && Contains("Frame Time"));
  const auto frame_time_line = s.find("Frame Time:");
  REQUIRE(frame_time_line != std::string::npos);
  const std::string ft = s.substr(frame_time_line, s.find('\n', frame_time_line) - frame_time_line);
  CHECK_THAT(bad("ms.bvh", replace(s, ft, "Frame Time: 33.333")), Contains("ms.bvh:") && Contains("Frame Time 33.333"));
  CHECK_THAT(bad("huge.bvh", replace(s, ft, "Frame Time: 1e300")), Contains("huge.bvh:") && Contains("outside"));
  // A stray number on the Frames or Frame Time line (which one would be meant?).
  CHECK_THAT(bad("frames2.bvh", replace(s, "Frames: 2", "Frames: 2 20")),
             Contains("frames2.bvh:22:") && Contains("Frames"));
  CHECK_THAT(bad("time2.bvh", replace(s, ft, "Frame Time: 0.5 junk 0.016667")),
             Contains("time2.bvh:23:") && Contains("Frame Time"));
  CHECK(parse_error([&] {
          spit(dir / "detached.bvh", replace(replace(s, "Frames: 2", "Frames : 2"), ft, "Frame Time : 0.0333333"));
          mocap::load_bvh((dir / "detached.bvh").string(), 30.0);
        }) == "");
  CHECK_THAT(bad("endjoint.bvh",
                 replace(s, "        OFFSET 0 -45 0\n      }", "        OFFSET 0 -45 0\n        JOINT Toe\n      }")),
             Contains("endjoint.bvh:17:") && Contains("inside an End Site"));
  CHECK_THAT(bad("sign.bvh", replace(s, "5 90 0 0 0 90 90", "5 90 0 0 0 +-90 90")),
             Contains("sign.bvh:25:") && Contains("+-90"));
  CHECK_THAT(bad("notbvh.bvh", "hello\n"), Contains("notbvh.bvh:1:"));
  CHECK_THAT(bad("empty.bvh", ""), Contains("empty.bvh:") && Contains("HIERARCHY"));
}

TEST_CASE("a BVH whose joints and frames would take gigabytes is refused before they are allocated", "[mocap][bvh]") {
  // Joints without channels cost no bytes per frame line, but 96 B per frame each once loaded.
  const auto dir = test::temp_dir("mocap_bvh_big");
  std::string s = "HIERARCHY\nROOT Hips\n{\n  OFFSET 0 90 0\n  CHANNELS 1 Yposition\n";
  for (int i = 0; i < 400; ++i) s += "  JOINT J" + std::to_string(i) + "\n  {\n    OFFSET 1 0 0\n    CHANNELS 0\n  }\n";
  const long frames = mocap::kMaxJointFrames / 401 + 1;
  s += "}\nMOTION\nFrames: " + std::to_string(frames) + "\nFrame Time: 0.01\n";
  for (long t = 0; t < frames; ++t) s += "0\n";
  spit(dir / "wide.bvh", s);
  const std::string err = parse_error([&] { mocap::load_bvh((dir / "wide.bvh").string(), 30.0); });
  CHECK_THAT(err, Contains("wide.bvh:2008:") && Contains(std::to_string(frames) + " frames x 401 joints") &&
                      Contains("split the take"));

  std::string many = "HIERARCHY\nROOT Hips\n{\n  OFFSET 0 90 0\n  CHANNELS 1 Yposition\n";
  for (int i = 0; i < mocap::kMaxJoints; ++i)
    many += "  JOINT J" + std::to_string(i) + "\n  {\n    OFFSET 1 0 0\n  }\n";
  spit(dir / "many.bvh", many);
  CHECK_THAT(parse_error([&] { mocap::load_bvh((dir / "many.bvh").string(), 30.0); }),
             Contains("many.bvh:") && Contains("1001 joints"));
}

TEST_CASE("load_motion picks the parser by extension and content", "[mocap]") {
  CHECK(mocap::load_motion(kFix + "tiny_cm.bvh").format == mocap::Format::kBvh);
  CHECK(mocap::load_motion(kFix + "tiny.amc").format == mocap::Format::kAsfAmc);
  const auto dir = test::temp_dir("mocap_load_motion");
  spit(dir / "notes.txt", "hello, world\n");
  CHECK_THROWS_WITH(mocap::load_motion((dir / "notes.txt").string()), Contains("unknown motion format"));
  CHECK_THROWS_WITH(mocap::load_motion((dir / "missing.bvh").string()), Contains("no such file"));
  CHECK_THROWS_WITH(mocap::load_motion(dir.string()), Contains("not a regular file"));
  CHECK_THROWS_WITH(mocap::load_motion("/dev/null"), Contains("/dev/null: not a regular file"));
}
