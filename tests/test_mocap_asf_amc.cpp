// Acclaim ASF/AMC importer on hand-written fixtures: forward kinematics, units, line endings, errors.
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
constexpr double kUnit = 0.0254 / 0.45;  // metres per ASF unit at ":units length 0.45"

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

// The message of the ParseError `f` throws ("" if it throws none).
std::string parse_error(const std::function<void()>& f) {
  try {
    f();
  } catch (const mocap::ParseError& e) {
    return e.what();
  }
  return "";
}

}  // namespace

TEST_CASE("ASF/AMC forward kinematics follows the Acclaim convention", "[mocap][asf]") {
  const auto m = mocap::load_amc(kFix + "tiny.asf", kFix + "tiny.amc");
  REQUIRE(m.frames() == 2);
  CHECK(m.fps == 60.0);  // from descriptions.tsv beside it: AMC has no rate of its own
  CHECK(m.metres_per_unit == Approx(kUnit));
  // root, one joint per bone at its start, then the leaf bone's end.
  REQUIRE(m.joint_names == std::vector<std::string>{"root", "lhipjoint", "lfemur", "ltibia", "ltibia_end"});
  CHECK(m.parents == std::vector<int>{-1, 0, 1, 2, 3});

  // Frame 1 is the rest pose: the hip 1 unit to +X, then the leg straight down.
  const double u = kUnit;
  CHECK(m.p_world_m.at(0, 0).isApprox(Vec3(0, 18 * u, 0)));
  CHECK(m.p_world_m.at(0, 2).isApprox(Vec3(u, 18 * u, 0)));
  CHECK(m.p_world_m.at(0, 4).isApprox(Vec3(u, 9 * u, 0)));
  for (int j = 0; j < m.joints(); ++j) CHECK(m.rot(0, j).isApprox(core::Mat3::Identity()));

  // Frame 2 (worked by hand): root ry 90; lfemur rx 90 in an axis frame turned 90 degrees about Y, i.e. a
  // turn of 90 degrees about -Z: the thigh swings from -Y to -X, then the root's yaw takes it to +Z; ltibia
  // rx 90 folds the shin from the thigh's -Y to its -Z, which ends up along -X.
  const Vec3 root(u, 18 * u, 0);
  const Vec3 hip = root + Vec3(0, 0, -u);
  const Vec3 knee = hip + Vec3(0, 0, 4.5 * u);
  const Vec3 ankle = knee + Vec3(-4.5 * u, 0, 0);
  CHECK((m.p_world_m.at(1, 0) - root).norm() < 1e-12);
  CHECK((m.p_world_m.at(1, 2) - hip).norm() < 1e-12);
  CHECK((m.p_world_m.at(1, 3) - knee).norm() < 1e-12);
  CHECK((m.p_world_m.at(1, 4) - ankle).norm() < 1e-12);
  // And the same through the formula L = L_parent * C * M * C^-1 written with the core Euler helpers.
  const core::Mat3 L_root = core::euler_to_matrix(core::acclaim_order_to_product_order("XYZ"), Vec3(0, M_PI / 2, 0));
  const core::Mat3 C = core::rot_y(M_PI / 2);
  const core::Mat3 L_femur = L_root * C * core::rot_x(M_PI / 2) * C.transpose();
  CHECK(m.rot(1, 2).isApprox(L_femur, 1e-12));
  CHECK(m.rot(1, 3).isApprox(L_femur * core::rot_x(M_PI / 2), 1e-12));
}

TEST_CASE("ASF/AMC accept CRLF, Latin-1 headers and radians", "[mocap][asf]") {
  const auto dir = test::temp_dir("mocap_asf_eol");
  std::string asf = slurp(kFix + "tiny.asf");
  std::string amc = slurp(kFix + "tiny.amc");
  // HDM05 headers hold a Latin-1 byte (u-umlaut); CMU files mix CRLF and LF.
  amc = replace(amc, "#!OML:ASF tiny.asf", "#!OML:ASF X:\\f\xFCr Bonn\\tiny.asf");
  std::string crlf;
  for (size_t i = 0; i < amc.size(); ++i) {
    if (amc[i] == '\n' && (i % 3 == 0 || i > amc.size() / 2))
      crlf += "\r\n";
    else
      crlf += amc[i];
  }
  std::string asf_crlf;
  for (char c : asf) asf_crlf += c == '\n' ? std::string("\r\n") : std::string(1, c);
  spit(dir / "t.asf", asf_crlf);
  spit(dir / "t.amc", crlf);
  const auto a = mocap::load_amc((dir / "t.asf").string(), (dir / "t.amc").string(), 120.0);
  const auto b = mocap::load_amc(kFix + "tiny.asf", kFix + "tiny.amc");
  CHECK(a.fps == 120.0);
  REQUIRE(a.frames() == b.frames());
  for (int j = 0; j < a.joints(); ++j) CHECK((a.p_world_m.at(1, j) - b.p_world_m.at(1, j)).norm() < 1e-12);

  // ":RADIANS" in the AMC: pi/2 means what 90 means in degrees.
  std::string rad = replace(slurp(kFix + "tiny.amc"), ":DEGREES", ":RADIANS");
  rad = replace(rad, "root 1 18 0 0 90 0", "root 1 18 0 0 1.5707963267948966 0");
  rad = replace(rad, "lfemur 90 0 0", "lfemur 1.5707963267948966 0 0");
  rad = replace(rad, "ltibia 90", "ltibia 1.5707963267948966");
  spit(dir / "r.amc", rad);
  const auto r = mocap::load_amc(kFix + "tiny.asf", (dir / "r.amc").string(), 60.0);
  for (int j = 0; j < r.joints(); ++j) CHECK((r.p_world_m.at(1, j) - b.p_world_m.at(1, j)).norm() < 1e-12);
}

TEST_CASE("an AMC that stops inside its last frame loses only that frame", "[mocap][asf]") {
  const auto dir = test::temp_dir("mocap_amc_tail");
  const std::string amc = slurp(kFix + "tiny.amc");
  spit(dir / "cut.amc", amc.substr(0, amc.rfind("ltibia 90")));  // frame 2 without its ltibia line
  const auto m = mocap::load_amc(kFix + "tiny.asf", (dir / "cut.amc").string(), 60.0);
  CHECK(m.frames() == 1);
  spit(dir / "cut2.amc", amc.substr(0, amc.rfind("0 0 0") + 2));  // ends inside the lfemur line
  CHECK(mocap::load_amc(kFix + "tiny.asf", (dir / "cut2.amc").string(), 60.0).frames() == 1);
}

TEST_CASE("malformed ASF/AMC give errors that name the file and line", "[mocap][asf]") {
  const auto dir = test::temp_dir("mocap_asf_bad");
  const std::string asf = slurp(kFix + "tiny.asf");
  const std::string amc = slurp(kFix + "tiny.amc");
  auto bad_asf = [&](const std::string& name, const std::string& text) {
    spit(dir / name, text);
    return parse_error([&] { mocap::load_amc((dir / name).string(), kFix + "tiny.amc", 60.0); });
  };
  auto bad_amc = [&](const std::string& name, const std::string& text) {
    spit(dir / name, text);
    return parse_error([&] { mocap::load_amc(kFix + "tiny.asf", (dir / name).string(), 60.0); });
  };
  // ASF: bad number (line 27), unknown bone in the hierarchy (line 47), truncated inside a bone, bad dof.
  CHECK_THAT(bad_asf("num.asf", replace(asf, "length 4.5\n     axis 0 90", "length 4.x5\n     axis 0 90")),
             Contains("num.asf:27:") && Contains("4.x5"));
  CHECK_THAT(bad_asf("hier.asf", replace(asf, "lfemur ltibia", "lfemur lknee")),
             Contains("hier.asf:47:") && Contains("lknee"));
  CHECK_THAT(bad_asf("cut.asf", asf.substr(0, asf.find("dof rx\n"))), Contains("cut.asf:") && Contains("truncated"));
  CHECK_THAT(bad_asf("dof.asf", replace(asf, "dof rx ry rz", "dof rx ry rq")),
             Contains("dof.asf:29:") && Contains("rq"));
  CHECK_THAT(bad_asf("nohier.asf", asf.substr(0, asf.find(":hierarchy"))),
             Contains("nohier.asf:") && Contains(":hierarchy"));
  CHECK_THAT(bad_asf("orphan.asf", replace(asf, "    lfemur ltibia\n", "")),
             Contains("orphan.asf:") && Contains("ltibia"));
  // AMC: unknown bone (line 10), wrong value count (line 7), bad number, incomplete frame before the next one.
  CHECK_THAT(bad_amc("bone.amc", replace(amc, "lfemur 90 0 0", "lfemurx 90 0 0")),
             Contains("bone.amc:10:") && Contains("lfemurx"));
  CHECK_THAT(bad_amc("count.amc", replace(amc, "lfemur 0 0 0", "lfemur 0 0")),
             Contains("count.amc:6:") && Contains("3 values"));
  CHECK_THAT(bad_amc("nan.amc", replace(amc, "ltibia 0", "ltibia nan")), Contains("nan.amc:7:") && Contains("nan"));
  CHECK_THAT(bad_amc("hole.amc", replace(amc, "ltibia 0\n", "")), Contains("hole.amc:") && Contains("ltibia"));
  CHECK_THAT(bad_amc("empty.amc", ":FULLY-SPECIFIED\n:DEGREES\n"), Contains("empty.amc:") && Contains("no frames"));
  CHECK_THAT(bad_amc("order.amc", replace(amc, "\n2\n", "\n3\n")), Contains("order.amc:8:") && Contains("follows"));
  // A frame number near the long range (frame_number + 1 would overflow) and a sign after '+'.
  CHECK_THAT(bad_amc("big.amc", replace(amc, "\n1\n", "\n9223372036854775807\n")),
             Contains("big.amc:") && Contains("out of range"));
  CHECK_THAT(bad_amc("sign.amc", replace(amc, "ltibia 0", "ltibia +-1")), Contains("sign.amc:7:") && Contains("+-1"));
  // A second dof line would add to the first and be blamed on the AMC.
  CHECK_THAT(bad_asf("dof2.asf", replace(asf, "    dof rx\n", "    dof rx\n    dof ry\n")),
             Contains("dof2.asf:41:") && Contains("second dof line"));
  // A length unit off by 10x or more: the body would be 5.6 cm or 5.6 m from root to foot.
  CHECK_THAT(bad_asf("units.asf", replace(asf, "length 0.45", "length 4.5")),
             Contains("units.asf:6:") && Contains("longest chain") && Contains("0.0564"));
  CHECK_THAT(bad_asf("units2.asf", replace(asf, "length 0.45", "length 0.045")),
             Contains("units2.asf:6:") && Contains("5.64 m"));
}

TEST_CASE("an ASF with more bones than the importer holds is refused where the limit is crossed", "[mocap][asf]") {
  // Bones without dofs cost the AMC no bytes per frame but each one 96 B per frame in memory.
  const auto dir = test::temp_dir("mocap_asf_many");
  std::string asf = slurp(kFix + "tiny.asf");
  std::string extra;
  for (int i = 0; i < mocap::kMaxJoints; ++i) {
    extra += "  begin\n     id " + std::to_string(10 + i) + "\n     name x" + std::to_string(i) +
             "\n     direction 1 0 0\n     length 0.1\n     axis 0 0 0  XYZ\n  end\n";
  }
  asf = replace(asf, ":hierarchy", extra + ":hierarchy");  // refused in :bonedata, before the hierarchy
  spit(dir / "many.asf", asf);
  const std::string err = parse_error([&] { mocap::load_amc((dir / "many.asf").string(), kFix + "tiny.amc", 60.0); });
  CHECK_THAT(err, Contains("many.asf:") && Contains("1001 joints") && Contains("at most 1000"));
}

TEST_CASE("check_import_size bounds joints and frames x joints", "[mocap]") {
  CHECK_NOTHROW(mocap::check_import_size("a.bvh", 3, 100'000, 200));
  CHECK_THAT(parse_error([] { mocap::check_import_size("a.bvh", 3, 100'001, 200); }),
             Contains("a.bvh:3:") && Contains("100001 frames x 200 joints") && Contains("split the take"));
  CHECK_THAT(parse_error([] { mocap::check_import_size("a.bvh", 7, 1, mocap::kMaxJoints + 1); }),
             Contains("a.bvh:7:") && Contains("1001 joints"));
}

TEST_CASE("find_asf_for finds the skeleton of CMU and HDM05 layouts", "[mocap][asf]") {
  const auto dir = test::temp_dir("mocap_find_asf");
  std::filesystem::create_directories(dir / "07");
  std::filesystem::create_directories(dir / "hdm" / "asf");
  std::filesystem::create_directories(dir / "hdm" / "squat");
  for (const auto& p : {dir / "07" / "07.asf", dir / "07" / "07_03.amc", dir / "hdm" / "asf" / "HDM_bd.asf",
                        dir / "hdm" / "asf" / "HDM_b.asf", dir / "hdm" / "squat" / "HDM_bd_squat_001_120.amc"}) {
    spit(p, "");
  }
  CHECK(mocap::find_asf_for((dir / "07" / "07_03.amc").string()) == (dir / "07" / "07.asf").string());
  CHECK(mocap::find_asf_for((dir / "hdm" / "squat" / "HDM_bd_squat_001_120.amc").string()) ==
        (dir / "hdm" / "asf" / "HDM_bd.asf").string());
  CHECK_FALSE(mocap::find_asf_for((dir / "hdm" / "squat" / "nothing.amc").string()).has_value());
}

TEST_CASE("descriptions.tsv lookup", "[mocap][descriptions]") {
  const auto d = mocap::Descriptions::load(kFix + "descriptions.tsv");
  CHECK(d.size() == 2);
  const auto* e = d.lookup("tiny");
  REQUIRE(e);
  CHECK(e->fps == 60.0);
  CHECK(e->description == "tiny test clip");
  CHECK(e->text == "A tiny person lifts a leg.");
  REQUIRE(d.lookup("other"));
  CHECK(d.lookup("other")->fps == 0.0);
  CHECK(d.lookup("absent") == nullptr);
  const auto f = mocap::Descriptions::for_file(kFix + "tiny.amc");
  REQUIRE(f.has_value());
  CHECK(f->description == "tiny test clip");
  CHECK_FALSE(mocap::Descriptions::for_file(kFix + "nothing.bvh").has_value());

  const auto dir = test::temp_dir("mocap_desc_bad");
  spit(dir / "descriptions.tsv", "# stem\tfps\na\t120\tx\t\nb\tfast\ty\t\n");
  CHECK_THAT(parse_error([&] { mocap::Descriptions::load((dir / "descriptions.tsv").string()); }),
             Contains("descriptions.tsv:3:") && Contains("fast"));
  spit(dir / "descriptions.tsv", "# stem\tfps\na\t120\tx\t\nb\t0.001\ty\t\n");  // resampled, hours of frames
  CHECK_THAT(parse_error([&] { mocap::Descriptions::load((dir / "descriptions.tsv").string()); }),
             Contains("descriptions.tsv:3:") && Contains("fps must be in [1, 1000]"));
  // An AMC with no rate anywhere is refused, not guessed.
  const auto bare = test::temp_dir("mocap_desc_none");
  spit(bare / "x.amc", slurp(kFix + "tiny.amc"));
  CHECK_THROWS_WITH(mocap::load_amc(kFix + "tiny.asf", (bare / "x.amc").string()), Contains("frame rate"));
}
