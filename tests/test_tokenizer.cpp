// Tokenizer: 36-float slot layout, masking of absent slots, changing active sets, the frame grid, alignment.
#include <catch2/catch.hpp>

#include <cmath>
#include <vector>

#include "pipeline/stream/tokenizer.h"

using namespace ego4o;
using namespace ego4o::stream;
using core::Mat3;

namespace {

constexpr double kPi = 3.14159265358979323846;

// Distinct, recognisable values for every (frame, location).
Mat3 bone_rot(int64_t k, int loc) { return core::axis_angle_to_matrix(Vec3(0.1 * loc + 0.01 * k, 0.3, -0.2 * loc)); }
Vec3 bone_acc(int64_t k, int loc) { return Vec3(30.0 * loc + k, -60.0 + k, 3.0 * k * loc); }

CalibratedFrame frame(int64_t k, core::ImuMask present = core::kAllImus) {
  CalibratedFrame f;
  f.index = k;
  f.t_ns = k * 33'333'333;
  f.newest_sample_t_ns = f.t_ns - 1000;
  for (int loc = 0; loc < core::kNumImuLocations; ++loc) {
    auto& imu = f.imus[loc];
    imu.present = present & (1u << loc);
    // Absent sensors still carry garbage here: the tokenizer must not let it through.
    imu.R_world_bone = bone_rot(k, loc);
    imu.acc_world_mps2 = bone_acc(k, loc);
  }
  return f;
}

bool slot_is_zero(const TokenStep& s, int slot) {
  for (float v : s.slot(slot)) {
    if (v != 0.0f) return false;
  }
  return true;
}

}  // namespace

TEST_CASE("a token step is 6 slots x 4 frames x (acc/30, first two rows of R), frame-major", "[tokenizer]") {
  static_assert(kTokenValues == 36 && kStepValues == 216);
  Tokenizer tok;
  std::optional<TokenStep> step;
  for (int64_t k = 40; k < 44; ++k) {
    step = tok.push(frame(k));
    if (k < 43) CHECK_FALSE(step);
  }
  REQUIRE(step);
  CHECK(step->step == 10);
  CHECK(step->t_ns == 43 * 33'333'333);
  CHECK(step->newest_sample_t_ns == 43 * 33'333'333 - 1000);
  CHECK(step->present == core::kAllImus);
  CHECK(slot_is_zero(*step, 0));  // root: never an IMU
  for (int loc = 0; loc < core::kNumImuLocations; ++loc) {
    const int slot = core::slot_of(static_cast<core::ImuLocation>(loc));
    CHECK(slot == loc + 1);
    for (int f = 0; f < 4; ++f) {
      const int64_t k = 40 + f;
      const float* v = step->values.data() + slot * 36 + f * 9;
      const Vec3 a = bone_acc(k, loc) / 30.0;
      const Mat3 R = bone_rot(k, loc);
      for (int i = 0; i < 3; ++i) CHECK(v[i] == Approx(a(i)).margin(1e-6));
      // First two ROWS: m00 m01 m02 m10 m11 m12.
      CHECK(v[3] == Approx(R(0, 0)).margin(1e-6));
      CHECK(v[4] == Approx(R(0, 1)).margin(1e-6));
      CHECK(v[5] == Approx(R(0, 2)).margin(1e-6));
      CHECK(v[6] == Approx(R(1, 0)).margin(1e-6));
      CHECK(v[7] == Approx(R(1, 1)).margin(1e-6));
      CHECK(v[8] == Approx(R(1, 2)).margin(1e-6));
    }
  }
}

TEST_CASE("an absent sensor's slot is all zeros whatever its input held", "[tokenizer]") {
  Tokenizer tok;
  const core::ImuMask no_lw_rp = core::kAllImus & ~(1u << 1) & ~(1u << 4);
  std::optional<TokenStep> s;
  for (int64_t k = 0; k < 4; ++k) s = tok.push(frame(k, no_lw_rp));
  REQUIRE(s);
  CHECK(s->present == no_lw_rp);
  CHECK(slot_is_zero(*s, 2));  // LW
  CHECK(slot_is_zero(*s, 5));  // RP
  CHECK_FALSE(slot_is_zero(*s, 1));
  // Present in only 3 of the 4 frames (a sensor dropping out mid-step): the whole slot is zero.
  for (int64_t k = 4; k < 8; ++k) s = tok.push(frame(k, k == 6 ? core::kAllImus & ~(1u << 2) : core::kAllImus));
  REQUIRE(s);
  CHECK(s->present == (core::kAllImus & ~(1u << 2)));
  CHECK(slot_is_zero(*s, 3));  // RW
  CHECK_FALSE(slot_is_zero(*s, 4));
}

TEST_CASE("the active set may change between steps; each step keeps its own mask", "[tokenizer]") {
  Tokenizer tok;
  const std::vector<core::ImuMask> sets = {core::kAllImus, 0b10001, 0, 0b00110, core::kAllImus};
  std::vector<TokenStep> steps;
  for (size_t st = 0; st < sets.size(); ++st) {
    for (int f = 0; f < 4; ++f) {
      if (auto s = tok.push(frame(static_cast<int64_t>(st) * 4 + f, sets[st]))) steps.push_back(*s);
    }
  }
  REQUIRE(steps.size() == sets.size());
  for (size_t i = 0; i < steps.size(); ++i) {
    CHECK(steps[i].step == static_cast<int64_t>(i));
    CHECK(steps[i].present == sets[i]);
    for (int loc = 0; loc < core::kNumImuLocations; ++loc) {
      const bool present = steps[i].present & (1u << loc);
      CHECK(slot_is_zero(steps[i], loc + 1) == !present);
    }
  }
}

TEST_CASE("steps follow the frame grid; skipped frames drop the partial step", "[tokenizer]") {
  Tokenizer tok;
  for (int64_t k = 5; k < 8; ++k) CHECK_FALSE(tok.push(frame(k)));  // joined mid-step: waits for frame 8
  CHECK(tok.stats().frames_discarded == 3);
  CHECK_FALSE(tok.push(frame(8)));
  CHECK_FALSE(tok.push(frame(9)));
  CHECK_FALSE(tok.push(frame(11)));  // frame 10 was skipped upstream
  CHECK(tok.stats().frames_discarded == 3 + 2 + 1);
  std::optional<TokenStep> s;
  for (int64_t k = 16; k < 20; ++k) s = tok.push(frame(k));
  REQUIRE(s);
  CHECK(s->step == 4);
  for (int64_t k = 28; k < 32; ++k) s = tok.push(frame(k));
  CHECK(s->step == 7);  // steps 4 and 7: the estimator sees the hole in the step numbers
  // reset() drops a partial step.
  CHECK_FALSE(tok.push(frame(32)));
  tok.reset();
  for (int64_t k = 33; k < 36; ++k) CHECK_FALSE(tok.push(frame(k)));
  for (int64_t k = 36; k < 40; ++k) s = tok.push(frame(k));
  REQUIRE(s);
  CHECK(s->step == 9);
}

TEST_CASE("the alignment rotates accelerations and bone rotations of present slots only", "[tokenizer]") {
  Tokenizer tok;
  std::vector<TokenStep> steps;
  for (int64_t k = 0; k < 8; ++k) {
    if (auto s = tok.push(frame(k, 0b01011))) steps.push_back(*s);
  }
  REQUIRE(steps.size() == 2);
  const Mat3 R_align = core::rot_y(kPi / 2) * core::rot_x(0.1);
  for (int st = 0; st < 2; ++st) {
    auto aligned = steps[st].values;
    rotate_step(aligned, R_align);
    for (int loc = 0; loc < core::kNumImuLocations; ++loc) {
      const int slot = loc + 1;
      for (int f = 0; f < 4; ++f) {
        const size_t base = static_cast<size_t>(slot) * 36 + f * 9;
        if (!(0b01011 & (1u << loc))) {
          for (int j = 0; j < 9; ++j) REQUIRE(aligned[base + j] == 0.0f);
          continue;
        }
        const int64_t k = st * 4 + f;
        const Vec3 a = R_align * bone_acc(k, loc) / 30.0;
        const core::Sixd r = core::to_6d_rows(R_align * bone_rot(k, loc));
        for (int i = 0; i < 3; ++i) CHECK(aligned[base + i] == Approx(a(i)).margin(1e-5));
        for (int i = 0; i < 6; ++i) CHECK(aligned[base + 3 + i] == Approx(r[i]).margin(1e-5));
      }
    }
    for (int j = 0; j < 36; ++j) CHECK(aligned[j] == 0.0f);  // root slot
    CHECK(aligned != steps[st].values);
    auto same = steps[st].values;
    rotate_step(same, Mat3::Identity());
    for (size_t j = 0; j < same.size(); ++j) CHECK(same[j] == Approx(steps[st].values[j]).margin(1e-6));
  }
}
