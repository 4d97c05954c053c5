// The daemon's libtorch estimator: the decoder's receptive field, tail decoding equal to full decoding, and
// the incremental estimator giving the naive one's local pose with a continuous root path, where it starts over after
// lost steps and a new calibration, and the check of the stream rate against the model's.
// libtorch first: its glog defines CHECK, and Catch's CHECK must be the one that stays defined.
#include <torch/torch.h>
#include <catch2/catch.hpp>

#include <cmath>
#include <random>

#include "daemon/capture_estimator.h"
#include "pipeline/capture/capture_model.h"
#include "pipeline/core/rotation.h"
#include "pipeline/core/skeleton.h"
#include "pipeline/model/vqvae.h"
#include "tests/test_encoder_support.h"

using namespace ego4o;

namespace {

// make_vqvae's codebooks are zeros until training initialises them: give every code its own vector.
void random_codebooks(model::VqvaeImpl& vq) {
  torch::NoGradGuard ng;
  for (int p = 0; p < vq.num_parts(); ++p) vq.codebook(p).normal_();
}

// A tiny encoder model in memory (untrained: the receptive field and the equalities do not need training).
std::shared_ptr<capture::CaptureModel> tiny_capture_model(const model::VqvaeConfig& vc) {
  torch::manual_seed(3);
  auto m = std::make_shared<capture::CaptureModel>();
  m->kind = capture::CaptureKind::kEncoder;
  m->vqvae = model::make_vqvae(vc);
  random_codebooks(*m->vqvae);
  m->vqvae->eval();
  capture::EncoderConfig ec;
  ec.d_model = 32;
  ec.heads = 2;
  ec.layers1 = 1;
  ec.ffn1 = 64;
  ec.width2 = 32;
  ec.heads2 = 2;
  ec.layers2 = 1;
  ec.ffn2 = 64;
  ec.text_dim = 8;
  ec.image_dim = 8;
  m->encoder_config = ec;
  m->encoder = capture::MultiModalEncoder(ec, vc.codebook_size);
  m->encoder->eval();
  m->mean = torch::zeros({263});
  m->std = torch::ones({263}) * 0.05;
  m->std.narrow(0, 3, 1).fill_(0.0);  // root height exactly mean + 0: keep it at a plausible 0.9 m
  m->mean.narrow(0, 3, 1).fill_(0.9);
  return m;
}

model::VqvaeConfig receptive_config() {
  auto c = test::tiny_vqvae_config();
  c.depth = 3;  // the presets' depth and dilation growth: 9, 3, 1
  c.dilation_growth = 3;
  return c;
}

stream::TokenStep token_step(int64_t s, std::mt19937& rng) {
  std::normal_distribution<float> n(0.0f, 0.1f);
  stream::TokenStep st;
  st.step = s;
  st.newest_sample_t_ns = s * 133'333'333;
  st.present = core::kAllImus;
  for (int loc = 0; loc < core::kNumImuLocations; ++loc) {
    for (int k = 0; k < 4; ++k) {
      const auto six = core::to_6d_rows(core::rot_y(0.2 * loc + 0.01 * (4 * s + k)) * core::rot_x(n(rng)));
      float* v = st.values.data() + (loc + 1) * stream::kTokenValues + k * 9;
      for (int i = 0; i < 3; ++i) v[i] = n(rng);
      for (int i = 0; i < 6; ++i) v[3 + i] = static_cast<float>(six[i]);
    }
  }
  return st;
}

}  // namespace

TEST_CASE("decoding the last codes plus the decoder's context equals decoding the whole window", "[estimator]") {
  torch::manual_seed(1);
  const auto vc = receptive_config();
  auto vq = model::make_vqvae(vc);
  random_codebooks(*vq);
  vq->eval();
  torch::NoGradGuard ng;
  const int ctx = vc.decoder_context_codes();
  CHECK(ctx == 22);  // 87 frames of left context at 4 frames per code
  const int64_t t_codes = 37;
  const auto codes = torch::randint(vc.codebook_size, {1, vc.num_parts(), t_codes}, torch::kLong);
  const auto full = vq->decode_indices(codes);  // [1, 148, 263]
  REQUIRE(full.size(1) == 148);
  auto tail_of = [&](int64_t keep_codes, int64_t frames) {
    const auto part = vq->decode_indices(codes.narrow(2, t_codes - keep_codes, keep_codes));
    const auto a = part.narrow(1, part.size(1) - frames, frames);
    const auto b = full.narrow(1, full.size(1) - frames, frames);
    return (a - b).abs().max().item<double>();
  };
  // 2 codes of output (the newest 4 frames and the one before): exact with the context, not without it.
  CHECK(tail_of(2 + ctx, 5) < 1e-5);

  // The bound is the receptive field: codes before it cannot change the last 5 frames at all (bit for bit),
  // codes just inside it do.
  const auto last5 = [&](const at::Tensor& c) { return vq->decode_indices(c).narrow(1, 143, 5); };
  const int64_t first_needed = t_codes - (2 + ctx);
  auto outside = codes.clone();
  outside.narrow(2, 0, first_needed).random_(vc.codebook_size);
  CHECK((last5(outside) - full.narrow(1, 143, 5)).abs().max().item<double>() == 0.0);
  double inside_change = 0.0;
  for (int trial = 0; trial < 4; ++trial) {
    auto inside = codes.clone();
    inside.narrow(2, first_needed + 1, 1).random_(vc.codebook_size);
    inside_change = std::max(inside_change, (last5(inside) - full.narrow(1, 143, 5)).abs().max().item<double>());
  }
  CHECK(inside_change > 0.0);
}

TEST_CASE("predict_features_tail equals the tail of predict_features", "[estimator]") {
  auto m = tiny_capture_model(receptive_config());
  auto gen = at::detail::createCPUGenerator(9);
  const auto imu = torch::randn({2, 148, 5, 12}, gen);
  const auto active = torch::ones({2, 5});
  const auto full = capture::predict_features(*m, imu, active);
  const auto tail = capture::predict_features_tail(*m, imu, active, 5);
  REQUIRE(tail.sizes() == std::vector<int64_t>({2, 5, 263}));
  CHECK((tail - full.narrow(1, 143, 5)).abs().max().item<double>() < 1e-5);
  // Short windows (fewer codes than the context) decode everything.
  const auto short_imu = imu.narrow(1, 0, 40);
  CHECK((capture::predict_features_tail(*m, short_imu, active, 8) -
         capture::predict_features(*m, short_imu, active).narrow(1, 32, 8))
            .abs()
            .max()
            .item<double>() < 1e-5);
  CHECK_THROWS_AS(capture::predict_features_tail(*m, imu, active, 0), std::invalid_argument);
}

TEST_CASE("the incremental root path continues recover_from_ric from the previous frame", "[estimator]") {
  // 5 frames that turn (f0 = half the yaw increment) and move (f1, f2 planar velocity), with a pose (ric).
  auto gen = at::detail::createCPUGenerator(21);
  auto f = 0.1 * torch::randn({5, 263}, gen);
  f.select(1, 0).fill_(0.05);                   // 0.1 rad of yaw per frame
  f.select(1, 1).fill_(0.02);                   // 2 cm per frame sideways ...
  f.select(1, 2).fill_(0.04);                   // ... and 4 cm forwards, in the heading frame
  f.select(1, 3).fill_(0.9);                    // root height
  const auto rec = model::recover_from_ric(f);  // frame 0 at the origin with heading 0
  auto ra = rec.accessor<float, 3>();
  const double h_prev = 0.7;
  const core::Vec3 root_prev(1.5, 0.9, -2.0);
  std::array<std::array<core::Vec3, core::kBodyJoints>, 4> joints;
  std::array<double, 4> heading;
  daemon::continue_root_path(f, h_prev, root_prev, joints, heading);
  // The same motion placed in the world: rotated by the previous frame's heading, moved to its root.
  const core::Mat3 R = core::rot_y(h_prev);
  double max_err = 0.0;
  for (int k = 0; k < 4; ++k) {
    for (int j = 0; j < core::kBodyJoints; ++j) {
      const core::Vec3 p(ra[k + 1][j][0], ra[k + 1][j][1], ra[k + 1][j][2]);
      const core::Vec3 expect = R * p + core::Vec3(root_prev.x(), 0.0, root_prev.z());
      max_err = std::max(max_err, (joints[k][j] - expect).norm());
    }
    CHECK(heading[k] == Approx(h_prev - 2.0 * 0.05 * (k + 1)).margin(1e-6));
  }
  CHECK(max_err < 1e-5);
  CHECK((joints[3][0] - root_prev).norm() > 0.1);  // it did move: 4 frames of ~4.5 cm
}

TEST_CASE("the published rotations reproduce positions made on the rest skeleton", "[estimator]") {
  // A pose of random local rotations (up to ~70 degrees per joint), its positions by forward kinematics;
  // the rotations recovered from those positions must give the same positions again. The pelvis and the
  // upper spine have three children each: fitted to one direction only, the shoulders came out ~10 cm off.
  std::mt19937 rng(7);
  std::normal_distribution<double> n(0.0, 0.5);
  for (int trial = 0; trial < 20; ++trial) {
    std::vector<core::Mat3> R_local(core::kBodyJoints);
    for (auto& R : R_local) R = core::axis_angle_to_matrix(core::Vec3(n(rng), n(rng), n(rng)));
    const core::Vec3 pelvis(0.3, 0.9, -1.2);
    const auto fk = core::smpl_forward_kinematics(R_local, pelvis);
    std::array<core::Vec3, core::kBodyJoints> p;
    for (int j = 0; j < core::kBodyJoints; ++j) p[j] = fk.p_world_m[j];
    const auto q = daemon::local_rotations_from_joints(p);
    std::vector<core::Mat3> R_back(core::kBodyJoints);
    for (int j = 0; j < core::kBodyJoints; ++j) R_back[j] = core::quat_to_matrix(q[j]);
    const auto again = core::smpl_forward_kinematics(R_back, pelvis);
    double max_err_m = 0.0;
    for (int j = 0; j < core::kBodyJoints; ++j) max_err_m = std::max(max_err_m, (again.p_world_m[j] - p[j]).norm());
    INFO("trial " << trial);
    CHECK(max_err_m < 1e-6);
    // The pelvis's full orientation is recovered, not just its heading.
    CHECK((R_back[0] - R_local[0]).norm() < 1e-6);
  }
}

TEST_CASE("the incremental estimator gives the naive one's local pose and a continuous root path", "[estimator]") {
  auto m = tiny_capture_model(receptive_config());
  stream::EstimatorSpec spec;
  spec.kind = "capture";
  spec.window_tokens = 37;
  spec.incremental = true;
  daemon::CaptureEstimator inc(m, spec);
  spec.incremental = false;
  daemon::CaptureEstimator naive(m, spec);
  std::mt19937 rng(4);
  double max_local = 0.0, max_local_growing = 0.0, max_root_jump = 0.0, max_root_jump_naive = 0.0;
  core::Vec3 last_inc = core::Vec3::Zero(), last_naive = core::Vec3::Zero();
  for (int64_t s = 0; s < 60; ++s) {
    const auto st = token_step(s, rng);
    const auto a = inc.push_step(st);
    const auto b = naive.push_step(st);
    REQUIRE(a.size() == 4);
    REQUIRE(b.size() == 4);
    for (size_t k = 0; k < 4; ++k) {
      CHECK(a[k].frame_index == s * 4 + static_cast<int64_t>(k));
      CHECK(a[k].frame_index == b[k].frame_index);
      // Local pose: joints relative to the root, in the body's own heading frame.
      const core::Mat3 Ra = core::rot_y(-daemon::facing_yaw(a[k].p_world_m));
      const core::Mat3 Rb = core::rot_y(-daemon::facing_yaw(b[k].p_world_m));
      for (int j = 1; j < core::kBodyJoints; ++j) {
        const core::Vec3 da = Ra * (a[k].p_world_m[j] - a[k].p_world_m[0]);
        const core::Vec3 db = Rb * (b[k].p_world_m[j] - b[k].p_world_m[0]);
        double& m = s < spec.window_tokens ? max_local_growing : max_local;
        m = std::max(m, (da - db).norm());
      }
      if (s > 0 || k > 0) {
        const auto planar = [](const core::Vec3& v) { return core::Vec3(v.x(), 0.0, v.z()); };
        max_root_jump = std::max(max_root_jump, planar(a[k].root_m - last_inc).norm());
        max_root_jump_naive = std::max(max_root_jump_naive, planar(b[k].root_m - last_naive).norm());
      }
      last_inc = a[k].root_m;
      last_naive = b[k].root_m;
    }
  }
  INFO("max local difference while the window grows " << max_local_growing << " m, after it slides " << max_local
                                                      << " m; root step incremental " << max_root_jump << " naive "
                                                      << max_root_jump_naive);
  // Until the window is full both align their inputs to frame 0, so the network sees the same input and the
  // local poses agree to float rounding. Once it slides, each aligns to its own earlier output's facing,
  // which differs by the heading each integrated, so the inputs (and poses) differ slightly.
  CHECK(max_local_growing < 1e-4);
  CHECK(max_local < 0.05);
  // The incremental root moves by one frame's decoded velocity (0.05 m std here), never re-anchors; the naive
  // one re-integrates the whole window from its first frame each step.
  CHECK(max_root_jump < 0.5);
  CHECK(max_root_jump < max_root_jump_naive);
}

namespace {

// The estimator spec of the tests below: the capture kind over a short window (8 token steps).
stream::EstimatorSpec short_window_spec() {
  stream::EstimatorSpec spec;
  spec.kind = "capture";
  spec.window_tokens = 8;
  return spec;
}

double max_joint_gap(const std::vector<stream::PoseFrame>& a, const std::vector<stream::PoseFrame>& b,
                     const core::Mat3& R_a_b = core::Mat3::Identity(), const core::Vec3& t_a_b = core::Vec3::Zero()) {
  REQUIRE(a.size() == b.size());
  double gap = 0.0;
  for (size_t k = 0; k < a.size(); ++k) {
    CHECK(a[k].frame_index == b[k].frame_index);
    for (int j = 0; j < core::kBodyJoints; ++j) {
      gap = std::max(gap, (a[k].p_world_m[j] - (R_a_b * b[k].p_world_m[j] + t_a_b)).norm());
    }
  }
  return gap;
}

}  // namespace

TEST_CASE("after lost steps the estimator goes on from the last frame's facing and root, not the origin",
          "[estimator]") {
  auto m = tiny_capture_model(receptive_config());
  const stream::EstimatorSpec spec = short_window_spec();
  daemon::CaptureEstimator live(m, spec);
  std::mt19937 rng(5);
  std::vector<stream::PoseFrame> last;
  for (int64_t s = 0; s < 20; ++s) last = live.push_step(token_step(s, rng));
  const double facing = daemon::facing_yaw(last.back().p_world_m);
  const core::Vec3 root = last.back().root_m;
  INFO("last frame before the gap: facing " << facing << " rad, root " << root.transpose());
  REQUIRE(std::abs(facing) > 1e-3);  // else the test could not tell the anchor from the calibration heading
  REQUIRE(core::Vec3(root.x(), 0.0, root.z()).norm() > 1e-3);

  // Steps 20..22 are lost. From step 23 on, the window is the same as a fresh estimator's that gets the
  // steps turned by -facing (the body's frame at the gap): the outputs differ by that turn and the root.
  daemon::CaptureEstimator fresh(m, spec);
  const core::Mat3 R_world_body = core::rot_y(facing);
  const core::Vec3 offset(root.x(), 0.0, root.z());
  double gap = 0.0;
  for (int64_t s = 23; s < 40; ++s) {
    const auto st = token_step(s, rng);
    auto turned = st;
    stream::rotate_step(turned.values, R_world_body.transpose());
    gap = std::max(gap, max_joint_gap(live.push_step(st), fresh.push_step(turned), R_world_body, offset));
  }
  CHECK(gap < 1e-4);
}

TEST_CASE("a new calibration (world epoch) starts the estimator over at the origin facing +Z", "[estimator]") {
  auto m = tiny_capture_model(receptive_config());
  const stream::EstimatorSpec spec = short_window_spec();
  daemon::CaptureEstimator live(m, spec);
  std::mt19937 rng(6);
  for (int64_t s = 0; s < 20; ++s) (void)live.push_step(token_step(s, rng));  // before calibration
  // Same steps from 20 on, now stamped as the first calibrated world: as if the stream had begun there.
  daemon::CaptureEstimator fresh(m, spec);
  double gap = 0.0;
  for (int64_t s = 20; s < 35; ++s) {
    auto st = token_step(s, rng);
    st.world_epoch = 1;
    gap = std::max(gap, max_joint_gap(live.push_step(st), fresh.push_step(st)));
  }
  CHECK(gap < 1e-6);  // the same computation; a bound, not equality, in case a kernel rounds by batch history
}

TEST_CASE("a model is refused at a stream rate other than the one it was trained at", "[estimator]") {
  auto m = tiny_capture_model(test::tiny_vqvae_config());
  m->info = {{"training", {{"fps", 30.0}}}};
  stream::EstimatorSpec spec = short_window_spec();
  spec.model_dir = "models/x";
  spec.frame_rate_hz = 60;
  CHECK_THROWS_WITH(daemon::CaptureEstimator(m, spec),
                    Catch::Contains("stream.model_rate_hz 60: the model in models/x was trained at 30 fps"));
  spec.frame_rate_hz = 30;
  CHECK_NOTHROW(daemon::CaptureEstimator(m, spec));
}
