// Driver registry: the explicit table, lookups, errors that list the known drivers, factories.
#include <catch2/catch.hpp>

#include <string>

#include "drivers/registry.h"
#include "pipeline/core/config.h"

using namespace ego4o;
using namespace ego4o::drivers;

TEST_CASE("registry lists every driver once, in table order, with a factory of its kind") {
  const auto all = list_drivers();
  REQUIRE(all.size() >= 3);
  CHECK(all[0].name == "sim");
  CHECK(all[1].name == "replay");
  CHECK(all[2].name == "sim-camera");
  for (size_t i = 0; i < all.size(); ++i) {
    for (size_t j = i + 1; j < all.size(); ++j) CHECK(all[i].name != all[j].name);
    CHECK(!all[i].description.empty());
    if (all[i].kind == DriverKind::kImu) {
      CHECK(all[i].make_imu != nullptr);
      CHECK(all[i].make_camera == nullptr);
    } else {
      CHECK(all[i].make_camera != nullptr);
      CHECK(all[i].make_imu == nullptr);
    }
  }
}

TEST_CASE("find_driver finds by exact name") {
  REQUIRE(find_driver("sim") != nullptr);
  CHECK(find_driver("sim")->kind == DriverKind::kImu);
  CHECK(find_driver("sim-camera")->kind == DriverKind::kCamera);
  CHECK(find_driver("Sim") == nullptr);
  CHECK(find_driver("") == nullptr);
  CHECK(known_driver_names(DriverKind::kImu) == "sim, replay");
  CHECK(known_driver_names(DriverKind::kCamera) == "sim-camera");
}

TEST_CASE("unknown or wrong-kind drivers name the place and list the known ones") {
  DriverOptions opt;
  opt.source_file = "daemon.yaml";
  opt.line = 12;
  try {
    make_imu_source("slimevr2", opt);
    FAIL("no error");
  } catch (const UnknownDriverError& e) {
    const std::string m = e.what();
    CHECK(m.find("daemon.yaml:12:") == 0);
    CHECK(m.find("'slimevr2'") != std::string::npos);
    CHECK(m.find("known: sim, replay") != std::string::npos);
  }
  try {
    make_camera_source("sim", opt);
    FAIL("no error");
  } catch (const UnknownDriverError& e) {
    const std::string m = e.what();
    CHECK(m.find("is a imu driver, not a camera one") != std::string::npos);
    CHECK(m.find("known: sim-camera") != std::string::npos);
  }
  CHECK_THROWS_AS(make_imu_source("sim-camera", opt), UnknownDriverError);
}

TEST_CASE("factories build sources from an options block and pass config errors through") {
  DriverOptions opt;
  opt.source_file = "cfg.yaml";
  opt.options = YAML::Load("rate_hz: 100\nlocations: [H, RW]\nspeed: 0\nduration_s: 1\nnoise: off\n");
  auto src = make_imu_source("sim", opt);
  REQUIRE(src);
  CHECK(src->name() == "sim");
  CHECK(src->sensors().size() == 2);
  CHECK(src->stats().samples == 0);  // not started

  opt.options = YAML::Load("rate_hz: 100\nbogus: 1\n");
  opt.key_path = "imu[0].options";
  CHECK_THROWS_WITH(make_imu_source("sim", opt),
                    Catch::Contains("cfg.yaml:2: key 'imu[0].options.bogus' is not a known setting"));

  // A motion that cannot be loaded names the file, line and key of `motion`.
  opt.options = YAML::Load("rate_hz: 100\nmotion: /nonexistent/clip.bvh\n");
  CHECK_THROWS_WITH(make_imu_source("sim", opt), Catch::Contains("cfg.yaml:2: key 'imu[0].options.motion'") &&
                                                     Catch::Contains("/nonexistent/clip.bvh"));

  DriverOptions cam;
  cam.options = YAML::Load("width: 64\nheight: 48\n");
  auto c = make_camera_source("sim-camera", cam);
  REQUIRE(c);
  REQUIRE(c->cameras().size() == 1);
  CHECK(c->cameras()[0].width == 64);

  DriverOptions rep;  // replay needs a path
  rep.options = YAML::Load("speed: 0\n");
  CHECK_THROWS_WITH(make_imu_source("replay", rep), Catch::Contains("key 'options.path' is required"));
  rep.options = YAML::Load("path: /nonexistent/x.ego4o\n");
  CHECK_THROWS_AS(make_imu_source("replay", rep), core::ConfigError);
}

TEST_CASE("every driver in configs/default.yaml builds through the registry") {
  const std::string file = std::string(EGO4O_SOURCE_DIR) + "/configs/default.yaml";
  const YAML::Node root = YAML::LoadFile(file);
  int built = 0;
  for (const char* list : {"imu", "camera"}) {
    if (!root[list]) continue;
    for (size_t i = 0; i < root[list].size(); ++i) {
      const YAML::Node e = root[list][i];
      DriverOptions opt;
      opt.options = e["options"];
      opt.source_file = file;
      opt.line = e.Mark().line + 1;
      opt.key_path = std::string(list) + "[" + std::to_string(i) + "].options";
      const std::string name = e["driver"].as<std::string>();
      if (std::string(list) == "imu") {
        CHECK(make_imu_source(name, opt) != nullptr);
      } else {
        CHECK(make_camera_source(name, opt) != nullptr);
      }
      ++built;
    }
  }
  CHECK(built >= 1);
}
