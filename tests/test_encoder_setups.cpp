// The 24 evaluation setups of Table 5, all five, and their parsing (imu_setups.h).
#include <catch2/catch.hpp>

#include <set>

#include "pipeline/capture/imu_setups.h"

using namespace ego4o;
using namespace ego4o::capture;

namespace {
constexpr core::ImuMask H = 1u << 0, LW = 1u << 1, RW = 1u << 2, LP = 1u << 3, RP = 1u << 4;
}

TEST_CASE("the 24 setups are IMUPoser's: 5 singles, 10 pairs, 9 triples without LP+RP+H", "[setups]") {
  const auto& s = paper_setups();
  REQUIRE(s.size() == 24);
  std::set<core::ImuMask> masks;
  int by_count[6] = {0, 0, 0, 0, 0, 0};
  for (const auto& x : s) {
    masks.insert(x.mask);
    by_count[sensor_count(x.mask)]++;
    CHECK(x.mask != 0);
    CHECK(x.mask != core::kAllImus);
  }
  CHECK(masks.size() == 24);
  CHECK(by_count[1] == 5);
  CHECK(by_count[2] == 10);
  CHECK(by_count[3] == 9);
  CHECK(masks.count(LP | RP | H) == 0);
  // Every other triple is there (10 triples minus the missing one).
  CHECK(masks.count(LW | RW | H) == 1);
  CHECK(masks.count(RW | LP | RP) == 1);
  CHECK(masks.count(LW | LP | RP) == 1);
  // Table 5's row order and names.
  CHECK(s.front().name == "H");
  CHECK(s[2].name == "LP+H");
  CHECK(s[13].name == "LW+RW+LP");
  CHECK(s.back().name == "RW+RP+H");
  CHECK(s[13].mask == (LW | RW | LP));
}

TEST_CASE("training draws from 25 setups: the 24 and all five", "[setups]") {
  const auto& t = training_setups();
  REQUIRE(t.size() == 25);
  CHECK(t.back().mask == core::kAllImus);
  CHECK(t.back().name == "all");
  CHECK_FALSE(is_paper_setup(core::kAllImus));
  CHECK(is_paper_setup(LW | RP));
  CHECK_FALSE(is_paper_setup(LP | RP | H));
}

TEST_CASE("setups parse in any order and case, with canonical names", "[setups]") {
  CHECK(parse_setup("rw+h").mask == (RW | H));
  CHECK(parse_setup("H+RW").name == "RW+H");
  CHECK(parse_setup(" LP + LW ").name == "LW+LP");
  CHECK(parse_setup("all").mask == core::kAllImus);
  CHECK(parse_setup("global").mask == core::kAllImus);
  CHECK(parse_setup("LW+RW+LP+RP+H").name == "all");
  CHECK_THROWS_WITH(parse_setup("LW+XX"), Catch::Contains("XX"));
  CHECK_THROWS_WITH(parse_setup("LW+lw"), Catch::Contains("twice"));
  CHECK_THROWS(parse_setup(""));
  CHECK_THROWS(parse_setup("LW+"));
  for (const auto& s : paper_setups()) CHECK(parse_setup(s.name).mask == s.mask);
  CHECK(setup_name(0) == "none");
}

TEST_CASE("setup lists expand paper/train and drop duplicates", "[setups]") {
  CHECK(parse_setups("H,LW+RW").size() == 2);
  CHECK(parse_setups("paper").size() == 24);
  CHECK(parse_setups("train").size() == 25);
  const auto l = parse_setups("all,paper,H");
  REQUIRE(l.size() == 25);
  CHECK(l.front().name == "all");
  CHECK(parse_setups("24,all").size() == 25);
  CHECK_THROWS(parse_setups(","));
  CHECK_THROWS_WITH(parse_setups("H,LW+QQ"), Catch::Contains("QQ"));
}
