// Feature statistics: HumanML3D's per-group std pooling on a hand-made case, normalisation, save/load.
#include <catch2/catch.hpp>
#include <cmath>
#include <fstream>
#include <limits>

#include "pipeline/features/stats.h"
#include "tests/test_support.h"

using namespace ego4o::features;

namespace {

// Four rows split over two sequences (1 + 3 rows); values chosen so that every group's pooled std is known.
std::vector<FeatureSeq> hand_made() {
  FeatureSeq a(1), b(3);
  auto row = [&](int r) -> float* { return r == 0 ? a.row(0) : b.row(r - 1); };
  const float x1[] = {0, 2, 0, 2}, x2[] = {0, 4, 0, 4}, x3[] = {1, 1, 3, 3}, x4[] = {0, 6, 0, 6};
  const float sgn[] = {-1, 1, -1, 1}, v193[] = {0, 0, 0, 4}, c[] = {1, 0, 1, 1};
  for (int r = 0; r < 4; ++r) {
    float* f = row(r);
    f[0] = 5.f;  // constant: pooled std 0 -> replaced by 1
    f[1] = x1[r];
    f[2] = x2[r];
    f[3] = x3[r];
    f[4] = x4[r];
    for (int k = 0; k < 126; ++k) f[67 + k] = static_cast<float>(k) * sgn[r];
    f[193] = v193[r];
    for (int k = 0; k < 4; ++k) f[259 + k] = c[r];
  }
  return {a, b};
}

}  // namespace

TEST_CASE("std is pooled per HumanML3D group (population std, no feat_bias)", "[features][stats]") {
  const auto s = compute_stats(hand_made());
  CHECK(s.mean[0] == Approx(5.0));
  CHECK(s.std[0] == Approx(1.0));  // zero-variance group falls back to 1
  CHECK(s.mean[1] == Approx(1.0));
  CHECK(s.mean[2] == Approx(2.0));
  CHECK(s.std[1] == Approx(1.5));  // mean of the per-dim stds 1 and 2
  CHECK(s.std[2] == Approx(1.5));
  CHECK(s.std[3] == Approx(1.0));  // ddof 0: {1,1,3,3} has std 1 (ddof 1 would give 1.1547)
  for (int d = 4; d < 67; ++d) CHECK(s.std[d] == Approx(3.0 / 63.0));
  for (int d = 67; d < 193; ++d) CHECK(s.std[d] == Approx(62.5));
  CHECK(s.mean[67 + 10] == Approx(0.0).margin(1e-6));
  CHECK(s.mean[193] == Approx(1.0));
  for (int d = 193; d < 259; ++d) CHECK(s.std[d] == Approx(std::sqrt(3.0) / 66.0));
  for (int d = 259; d < 263; ++d) {
    CHECK(s.mean[d] == Approx(0.75));
    CHECK(s.std[d] == Approx(std::sqrt(0.1875)));
  }
}

TEST_CASE("sequences with NaN are skipped; an empty set is an error", "[features][stats]") {
  auto seqs = hand_made();
  FeatureSeq bad(2);
  bad.at(1, 100) = std::numeric_limits<float>::quiet_NaN();
  seqs.push_back(bad);
  StatsAccumulator acc;
  for (const auto& f : seqs) acc.add(f);
  CHECK(acc.rows() == 4);
  CHECK(acc.skipped_sequences() == 1);
  CHECK(acc.finish().std[1] == Approx(1.5));
  CHECK_THROWS(StatsAccumulator().finish());
}

TEST_CASE("normalise and denormalise are inverse", "[features][stats]") {
  const auto s = compute_stats(hand_made());
  FeatureSeq f = hand_made()[1];
  const auto orig = f.data;
  s.normalize(f);
  CHECK(f.at(0, 1) == Approx((2.0 - 1.0) / 1.5));
  CHECK(f.at(0, 0) == Approx(0.0));
  s.denormalize(f);
  for (size_t i = 0; i < orig.size(); ++i) CHECK(f.data[i] == Approx(orig[i]).margin(1e-5));
}

TEST_CASE("stats save and load bit-identically; bad files name the file", "[features][stats]") {
  const auto dir = ego4o::test::temp_dir("features_stats");
  FeatureStats s;
  for (int d = 0; d < kFeatureDim; ++d) {
    s.mean[d] = 0.1f * static_cast<float>(d) - 3.3f;
    s.std[d] = 1.f / static_cast<float>(d + 3);
  }
  const std::string json = (dir / "stats.json").string(), raw = (dir / "stats.f32").string();
  s.save_json(json);
  s.save_raw(raw);
  const auto a = FeatureStats::load_json(json);
  const auto b = FeatureStats::load_raw(raw);
  CHECK(a.mean == s.mean);
  CHECK(a.std == s.std);
  CHECK(b.mean == s.mean);
  CHECK(b.std == s.std);

  std::ofstream(dir / "short.f32") << "abc";
  CHECK_THROWS_WITH(FeatureStats::load_raw((dir / "short.f32").string()), Catch::Contains("short.f32"));
  std::ofstream(dir / "bad.json") << "{\"format\": \"ego4o-feature-stats\", \"mean\": [1, 2]}";
  CHECK_THROWS_WITH(FeatureStats::load_json((dir / "bad.json").string()),
                    Catch::Contains("bad.json") && Catch::Contains("mean"));
  std::ofstream(dir / "junk.json") << "{not json";
  CHECK_THROWS_WITH(FeatureStats::load_json((dir / "junk.json").string()), Catch::Contains("junk.json"));
  CHECK_THROWS_WITH(FeatureStats::load_json((dir / "missing.json").string()), Catch::Contains("cannot open"));
  // A zero std would make normalisation divide by zero.
  FeatureStats z = s;
  z.std[7] = 0.f;
  z.save_raw(raw);
  CHECK_THROWS_WITH(FeatureStats::load_raw(raw), Catch::Contains("entry 7"));
}
