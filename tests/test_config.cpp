// Config loading: defaults, typed values, and errors naming file, line and key.
#include <catch2/catch.hpp>

#include "daemon/daemon_config.h"
#include "pipeline/core/config.h"

using namespace ego4o;

TEST_CASE("the shipped default config loads", "[config]") {
  const auto c = daemon::load_daemon_config(std::string(EGO4O_SOURCE_DIR) + "/configs/default.yaml");
  CHECK(c.publish.pub_endpoint == "tcp://127.0.0.1:5555");
  CHECK(c.stream.window_tokens == 37);
  CHECK_FALSE(c.imu.empty());
}

TEST_CASE("defaults apply to an empty config", "[config]") {
  const auto c = daemon::parse_daemon_config("{}");
  CHECK(c.model.threads == 1);
  CHECK(c.stream.model_rate_hz == 30.0);
  CHECK(c.publish.control_endpoint == "tcp://127.0.0.1:5556");
}

TEST_CASE("config errors name file, line and key", "[config]") {
  const std::string text =
      "model:\n"
      "  dir: models/default\n"
      "  threads: many\n";
  try {
    daemon::parse_daemon_config(text, "x.yaml");
    FAIL("expected an error");
  } catch (const core::ConfigError& e) {
    CHECK(e.file() == "x.yaml");
    CHECK(e.line() == 3);
    CHECK(e.key() == "model.threads");
    CHECK_THAT(e.what(), Catch::Contains("x.yaml:3") && Catch::Contains("model.threads"));
  }
  // Out of range.
  CHECK_THROWS_WITH(daemon::parse_daemon_config("stream:\n  window_tokens: 0\n"),
                    Catch::Contains("stream.window_tokens") && Catch::Contains(":2"));
  // A key that is not a name (a YAML sequence as a key).
  CHECK_THROWS_WITH(daemon::parse_daemon_config("publish:\n  ? [a, b]\n  : 1\n", "k.yaml"),
                    Catch::Contains("k.yaml:2") && Catch::Contains("a key must be a name"));
  // A typo is an unknown key, not silently ignored.
  CHECK_THROWS_WITH(daemon::parse_daemon_config("publish:\n  pub_endpont: tcp://x\n"),
                    Catch::Contains("publish.pub_endpont") && Catch::Contains("not a known setting"));
  // A driver entry without a driver name.
  CHECK_THROWS_WITH(daemon::parse_daemon_config("imu:\n  - options: {}\n"), Catch::Contains("imu[0].driver"));
  // A key given twice: yaml-cpp would keep the first and ignore the edit below it.
  CHECK_THROWS_WITH(daemon::parse_daemon_config("publish:\n  status_period_s: 1.0\n  status_period_s: 0.2\n", "d.yaml"),
                    Catch::Contains("d.yaml:3: key 'publish.status_period_s' is given twice (first at line 2)"));
  CHECK_THROWS_WITH(daemon::parse_daemon_config("imu:\n  - driver: sim\n    driver: replay\n", "d.yaml"),
                    Catch::Contains("d.yaml:3: key 'imu[0].driver' is given twice"));
  // Not YAML at all.
  CHECK_THROWS_WITH(daemon::parse_daemon_config("a: [1, 2\n", "broken.yaml"), Catch::Contains("broken.yaml"));
  CHECK_THROWS_WITH(daemon::load_daemon_config("/nonexistent/ego4o.yaml"), Catch::Contains("/nonexistent/ego4o.yaml"));
}

TEST_CASE("aliases are followed, but one that contains itself or expands without bound is refused", "[config]") {
  // Ordinary use: an anchor reused elsewhere.
  const auto ok = core::ConfigReader::from_string("a: &n {x: 1}\nb: *n\n", "ok.yaml");
  CHECK(ok.node()["b"]["x"].as<int>() == 1);
  // A mapping that holds itself, and a list that holds itself: a cycle, not a deep config.
  CHECK_THROWS_WITH(daemon::parse_daemon_config("stream: &a {calibration: *a}\n", "cyc.yaml"),
                    Catch::Contains("cyc.yaml:") && Catch::Contains("nests deeper than 32 levels"));
  CHECK_THROWS_WITH(core::ConfigReader::from_string("imu: &a [*a]\n", "cyc2.yaml"),
                    Catch::Contains("cyc2.yaml:") && Catch::Contains("an alias that refers to itself"));
  // Twenty levels of doubling: 2^20 values from 21 lines.
  std::string laughs = "a0: &a0 [x, x]\n";
  for (int i = 1; i <= 20; ++i) {
    laughs += "a" + std::to_string(i) + ": &a" + std::to_string(i) + " [*a" + std::to_string(i - 1) + ", *a" +
              std::to_string(i - 1) + "]\n";
  }
  CHECK_THROWS_WITH(core::ConfigReader::from_string(laughs, "laughs.yaml"),
                    Catch::Contains("laughs.yaml:") && Catch::Contains("more than 100000 values"));
}

TEST_CASE("infinity and NaN are refused for every number, naming the key", "[config]") {
  CHECK_THROWS_WITH(daemon::parse_daemon_config("stream:\n  calibration:\n    acc_std_max_mps2: .inf\n", "i.yaml"),
                    Catch::Contains("i.yaml:3") && Catch::Contains("stream.calibration.acc_std_max_mps2") &&
                        Catch::Contains("finite"));
  CHECK_THROWS_WITH(daemon::parse_daemon_config("publish:\n  status_period_s: .nan\n", "n.yaml"),
                    Catch::Contains("n.yaml:2") && Catch::Contains("publish.status_period_s"));
  auto r = core::ConfigReader::from_string("v: [1.0, -.inf]\nw: [1.5, 2.5]\n", "v.yaml");
  std::vector<double> v, w;
  CHECK_THROWS_WITH(r.get("v", v), Catch::Contains("v.yaml:1") && Catch::Contains("finite numbers only"));
  r.get("w", w);
  CHECK(w == std::vector<double>{1.5, 2.5});
}
