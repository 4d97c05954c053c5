// The simulated wearer on a real mocap clip of the shared data (skips without it).
#include <catch2/catch.hpp>

#include <cmath>
#include <filesystem>

#include "drivers/sim/sim.h"
#include "tests/test_drv_support.h"
#include "tests/test_support.h"

using namespace ego4o;
using namespace ego4o::drivers;

TEST_CASE("sim plays a mocap clip of the shared data through the same synthesis") {
  auto data = test::unpacked_data_or_skip();
  if (!data) return;
  const std::string clip = *data + "/bvh/bandai-namco-1/data/dataset-1_walk_normal_001.bvh";
  if (!std::filesystem::exists(clip)) {
    WARN("skipped: " << clip << " is absent");
    return;
  }
  sim::SimConfig c;
  c.motion = clip;
  c.rate_hz = 60;
  c.loop = false;
  c.speed = 0;
  c.noise = imu::NoiseConfig::off();
  auto src = sim::make_sim_source(c);
  test::CollectSink sink;
  test::run_to_end(*src, sink);
  const auto lw = test::of_location(sink.imu(), core::ImuLocation::LW);
  REQUIRE(lw.size() > 60);
  double max_dev = 0;
  for (const auto& s : lw) {
    CHECK(std::abs(s.q_world_sensor->norm() - 1.0) < 1e-9);
    max_dev = std::max(max_dev, std::abs(s.acc_mps2.norm() - 9.81));
  }
  CHECK(max_dev > 0.5);  // a walk moves the wrist
}
