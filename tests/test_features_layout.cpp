// Feature layout constants and the 6-part split (ego4o-code.md §1, conventions.md "Body parts").
#include <catch2/catch.hpp>
#include <set>
#include <vector>

#include "pipeline/features/layout.h"

using namespace ego4o::features;

namespace {
// Inclusive ranges a-b, as ego4o-code.md §1 writes them.
std::set<int> ranges(std::initializer_list<std::pair<int, int>> rs) {
  std::set<int> s;
  for (auto [a, b] : rs)
    for (int i = a; i <= b; ++i) s.insert(i);
  return s;
}
}  // namespace

TEST_CASE("layout constants match humanml3d.md §5", "[features][layout]") {
  CHECK(kRicBegin == 4);
  CHECK(ric_index(21) + 3 == kRotBegin);
  CHECK(kRotBegin == 67);
  CHECK(rot_index(21) + 6 == kVelBegin);
  CHECK(kVelBegin == 193);
  CHECK(vel_index(21) + 3 == kContactBegin);
  CHECK(kContactBegin == 259);
  CHECK(kContactBegin + 4 == kFeatureDim);
  int prev_end = 0;
  for (auto g : kStdGroups) {
    CHECK(g.begin == prev_end);
    prev_end = g.end;
  }
  CHECK(prev_end == kFeatureDim);
}

TEST_CASE("each of the 263 indices belongs to exactly one part", "[features][layout]") {
  std::vector<int> seen(kFeatureDim, 0);
  for (int p = 0; p < kNumParts; ++p) {
    const auto& idx = part_indices(p);
    CHECK(static_cast<int>(idx.size()) == kPartDims[p]);
    for (int i : idx) {
      REQUIRE(i >= 0);
      REQUIRE(i < kFeatureDim);
      ++seen[i];
    }
  }
  for (int i = 0; i < kFeatureDim; ++i) {
    INFO("index " << i);
    CHECK(seen[i] == 1);
  }
  CHECK_THROWS(part_indices(6));
}

TEST_CASE("part index sets equal the table of ego4o-code.md §1", "[features][layout]") {
  auto as_set = [](int p) { return std::set<int>(part_indices(p).begin(), part_indices(p).end()); };
  CHECK(as_set(kPartRoot) == ranges({{0, 3}, {193, 195}}));
  CHECK(as_set(kPartHead) == ranges({{10, 12},
                                     {19, 21},
                                     {28, 30},
                                     {37, 39},
                                     {46, 48},
                                     {79, 84},
                                     {97, 102},
                                     {115, 120},
                                     {133, 138},
                                     {151, 156},
                                     {202, 204},
                                     {211, 213},
                                     {220, 222},
                                     {229, 231},
                                     {238, 240}}));
  CHECK(as_set(kPartLeftArm) == ranges({{40, 42},
                                        {49, 51},
                                        {55, 57},
                                        {61, 63},
                                        {139, 144},
                                        {157, 162},
                                        {169, 174},
                                        {181, 186},
                                        {232, 234},
                                        {241, 243},
                                        {247, 249},
                                        {253, 255}}));
  CHECK(as_set(kPartRightArm) == ranges({{43, 45},
                                         {52, 54},
                                         {58, 60},
                                         {64, 66},
                                         {145, 150},
                                         {163, 168},
                                         {175, 180},
                                         {187, 192},
                                         {235, 237},
                                         {244, 246},
                                         {250, 252},
                                         {256, 258}}));
  CHECK(as_set(kPartLeftLeg) == ranges({{4, 6},
                                        {13, 15},
                                        {22, 24},
                                        {31, 33},
                                        {67, 72},
                                        {85, 90},
                                        {103, 108},
                                        {121, 126},
                                        {196, 198},
                                        {205, 207},
                                        {214, 216},
                                        {223, 225},
                                        {259, 260}}));
  CHECK(as_set(kPartRightLeg) == ranges({{7, 9},
                                         {16, 18},
                                         {25, 27},
                                         {34, 36},
                                         {73, 78},
                                         {91, 96},
                                         {109, 114},
                                         {127, 132},
                                         {199, 201},
                                         {208, 210},
                                         {217, 219},
                                         {226, 228},
                                         {261, 262}}));
}

TEST_CASE("part element order is the Ego4o partSeg order (per joint ric, rot, vel)", "[features][layout]") {
  CHECK(part_indices(kPartRoot) == std::vector<int>{0, 1, 2, 3, 193, 194, 195});
  // Left arm starts with joint 13: ric 40-42, rot 139-144, vel 232-234, then joint 16.
  const auto& la = part_indices(kPartLeftArm);
  CHECK(std::vector<int>(la.begin(), la.begin() + 13) ==
        std::vector<int>{40, 41, 42, 139, 140, 141, 142, 143, 144, 232, 233, 234, 49});
  const auto& rl = part_indices(kPartRightLeg);
  CHECK(rl[rl.size() - 2] == 261);
  CHECK(rl.back() == 262);
}

TEST_CASE("split_parts and merge_parts are inverse", "[features][layout]") {
  FeatureSeq f(3);
  for (size_t i = 0; i < f.data.size(); ++i) f.data[i] = static_cast<float>(i) * 0.5f - 7.f;
  const auto parts = split_parts(f);
  for (int p = 0; p < kNumParts; ++p) CHECK(parts[p].size() == static_cast<size_t>(3 * kPartDims[p]));
  // Row 1 of the head part begins with ric of joint 3 (index 10).
  CHECK(parts[kPartHead][kPartDims[kPartHead]] == f.at(1, 10));
  const auto back = merge_parts(parts, 3);
  CHECK(back.rows == 3);
  CHECK(back.data == f.data);
  auto bad = parts;
  bad[kPartLeftLeg].pop_back();
  CHECK_THROWS_AS(merge_parts(bad, 3), std::invalid_argument);
}
