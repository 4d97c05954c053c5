// CMU exp-map CSV importer on a hand-written 3-joint skeleton: the published row-vector kinematics, errors.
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
constexpr double kUnit = 0.0254 / 0.45;

void spit(const std::filesystem::path& p, const std::string& s) { std::ofstream(p, std::ios::binary) << s; }

std::string parse_error(const std::function<void()>& f) {
  try {
    f();
  } catch (const mocap::ParseError& e) {
    return e.what();
  }
  return "";
}

}  // namespace

TEST_CASE("exp-map rows follow the published row-vector forward kinematics", "[mocap][expmap]") {
  const auto m = mocap::load_expmap_csv(kFix + "tiny_expmap.csv", kFix + "tiny_skeleton.json");
  REQUIRE(m.frames() == 2);
  CHECK(m.fps == 120.0);
  CHECK(m.joint_names == std::vector<std::string>{"root", "hip", "knee"});
  // Row 0 by hand, x_i = offset_i * R_parent + x_parent with R_0 = expmap(0, pi/2, 0), R_1 = expmap(0, 0, pi/2) R_0:
  // x_1 = (1,0,0) Ry(90) = (0,0,1) plus the root; x_2 = (0,-2,0) Rz(90) Ry(90) = (0,0,-2) plus x_1.
  CHECK((m.p_world_m.at(0, 0) - kUnit * Vec3(0, 10, 0)).norm() < 1e-12);
  CHECK((m.p_world_m.at(0, 1) - kUnit * Vec3(0, 10, 1)).norm() < 1e-12);
  CHECK((m.p_world_m.at(0, 2) - kUnit * Vec3(0, 10, -1)).norm() < 1e-12);
  // Row-vector x_i = o R is column-vector x_i = R^T o: the world rotation (column form) is the transpose.
  const core::Mat3 R0 = core::axis_angle_to_matrix(Vec3(0, M_PI / 2, 0));
  CHECK(m.rot(0, 0).isApprox(R0.transpose(), 1e-12));
  // Row 1 is the rest pose.
  CHECK((m.p_world_m.at(1, 2) - kUnit * Vec3(1, 8, 0)).norm() < 1e-12);
  CHECK(mocap::load_expmap_csv(kFix + "tiny_expmap.csv", kFix + "tiny_skeleton.json", 60.0).fps == 60.0);
}

TEST_CASE("malformed exp-map files give errors that name the file and line", "[mocap][expmap]") {
  const auto dir = test::temp_dir("mocap_expmap_bad");
  const std::string skel = kFix + "tiny_skeleton.json";
  auto bad = [&](const std::string& name, const std::string& text) {
    spit(dir / name, text);
    return parse_error([&] { mocap::load_expmap_csv((dir / name).string(), skel); });
  };
  CHECK_THAT(bad("cols.csv", "0,0,0,0,0,0,0,0,0,0,0,0\n0,0,0,0,0,0,0,0,0,0,0\n"),
             Contains("cols.csv:2:") && Contains("11 values"));
  CHECK_THAT(bad("num.csv", "0,0,0,0,0,0,0,0,0,0,0,0\n0,0,0,0,0,0,0,0,0,0,x,0\n"),
             Contains("num.csv:2:") && Contains("column 11"));
  CHECK_THAT(bad("empty.csv", "\n\n"), Contains("empty.csv:") && Contains("no rows"));
  spit(dir / "ok.csv", "0,0,0,0,0,0,0,0,0,0,0,0\n");
  spit(dir / "skel.json", "{\"joints\": [{\"index\": 0, \"name\": \"r\", \"parent\": 3, \"offset\": [0, 0, 0]}]}");
  CHECK_THAT(parse_error([&] { mocap::load_expmap_csv((dir / "ok.csv").string(), (dir / "skel.json").string()); }),
             Contains("skel.json") && Contains("parent"));
  spit(dir / "skel2.json", "{\"joints\": [");
  CHECK_THAT(parse_error([&] { mocap::load_expmap_csv((dir / "ok.csv").string(), (dir / "skel2.json").string()); }),
             Contains("skel2.json") && Contains("JSON"));
}
