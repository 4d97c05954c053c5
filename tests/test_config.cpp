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
