// The dataset builder's path on the shared data: the feature round trip of every clip, and the synthetic
// wrist IMU of a real walk against an independent second difference and against the forearm direction.
#include <catch2/catch.hpp>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <string>
#include <vector>

#include "pipeline/core/skeleton.h"
#include "pipeline/dataset/builder.h"
#include "pipeline/dataset/catalog.h"
#include "pipeline/dataset/dataset.h"
#include "pipeline/features/humanml3d.h"
#include "pipeline/imu/imu.h"
#include "pipeline/mocap/retarget.h"
#include "tests/test_support.h"

using namespace ego4o;
using core::Mat3;
using core::Vec3;
namespace fs = std::filesystem;

namespace {

constexpr double kDeg = 180.0 / M_PI;
constexpr int kRowsMultiple = 4;  // the builder cuts feature rows to a multiple of 4 (builder.cpp)

double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

double angle_deg(const Vec3& a, const Vec3& b) { return std::atan2(a.cross(b).norm(), a.dot(b)) * kDeg; }

double wrap_pi(double a) { return std::remainder(a, 2 * M_PI); }

// The heading yaw alpha of feature row t: ric_j = rot_y(alpha) (p_j - root_xz) (humanml3d.md §5), fitted over
// joints 1..21 in the xz plane, so it is read off the stored ric block and the joints, not recomputed.
double ric_heading_rad(const features::FeatureSeq& f, const core::JointSeq& canonical, int t) {
  const Vec3 root = canonical.at(t, 0);
  double s = 0, c = 0;
  for (int j = 1; j < features::kJoints; ++j) {
    const Vec3 u = canonical.at(t, j) - root;
    const float* v = f.row(t) + features::ric_index(j);
    c += u.x() * v[0] + u.z() * v[2];
    s += u.z() * v[0] - u.x() * v[2];
  }
  return std::atan2(s, c);
}

// Mean and largest per-joint distance over the first `frames` frames, metres; no root subtraction, since
// the integrated root path is part of what the features must give back.
std::pair<double, double> joint_error_m(const core::JointSeq& a, const core::JointSeq& b, int frames) {
  double sum = 0, max = 0;
  for (int t = 0; t < frames; ++t)
    for (int j = 0; j < features::kJoints; ++j) {
      const double e = (a.at(t, j) - b.at(t, j)).norm();
      sum += e;
      max = std::max(max, e);
    }
  return {sum / (frames * features::kJoints), max};
}

// Pearson correlation of two 3-vector series, the three axes stacked (each axis centred on its own mean).
double correlation(const std::vector<Vec3>& a, const std::vector<Vec3>& b) {
  Vec3 ma = Vec3::Zero(), mb = Vec3::Zero();
  for (size_t i = 0; i < a.size(); ++i) {
    ma += a[i];
    mb += b[i];
  }
  ma /= static_cast<double>(a.size());
  mb /= static_cast<double>(b.size());
  double ab = 0, aa = 0, bb = 0;
  for (size_t i = 0; i < a.size(); ++i) {
    const Vec3 da = a[i] - ma, db = b[i] - mb;
    ab += da.dot(db);
    aa += da.squaredNorm();
    bb += db.squaredNorm();
  }
  return ab / std::sqrt(aa * bb);
}

double rms(const std::vector<Vec3>& a) {
  double s = 0;
  for (const auto& v : a) s += v.squaredNorm();
  return std::sqrt(s / static_cast<double>(a.size()));
}

double rms_diff(const std::vector<Vec3>& a, const std::vector<Vec3>& b) {
  double s = 0;
  for (size_t i = 0; i < a.size(); ++i) s += (a[i] - b[i]).squaredNorm();
  return std::sqrt(s / static_cast<double>(a.size()));
}

// The LW site written out from docs/DATA.md "Sensor sites" (not through imu::site_position): 0.88 of the
// way from the left elbow to the left wrist, plus 3 cm along the forearm bone frame's +Y (the back of the wrist).
Vec3 lw_site(const Vec3& elbow, const Vec3& wrist, const Mat3& R_world_forearm) {
  return elbow + 0.88 * (wrist - elbow) + R_world_forearm * Vec3(0.0, 0.03, 0.0);
}

}  // namespace

TEST_CASE("every shared clip: the HumanML3D features recover their joints within 1 mm, but for the f0 sign flips",
          "[dataset][data][features]") {
  const auto data = test::unpacked_data_or_skip();
  if (!data) return;
  const auto t0 = std::chrono::steady_clock::now();
  const dataset::BuildOptions o;  // the builder's defaults: 30 fps, windows of 150 frames
  std::vector<std::string> notes;
  const auto files = dataset::discover_sources({*data}, &notes);
  REQUIRE(files.size() >= 450);  // test_mocap_data: 458 motion files, less the template and the duplicates
  const features::FeatureExtractor extractor;  // the builder's (uniform skeleton on)

  struct Worst {
    double mm = 0;
    std::string clip;
    int start = 0;
    void add(double e, const std::string& c, int s) {
      if (e > mm) *this = {e, c, s};
    }
  } worst, worst_stored;
  double worst_max_mm = 0, sum_mm = 0;
  int clips = 0, short_clips = 0, skipped = 0, flipped_windows = 0, flipped_rows = 0;
  long windows = 0, frames = 0;
  std::vector<std::string> flipped;  // "clip @ start: stored MPJPE"
  for (const auto& f : files) {
    INFO(f.path);
    dataset::LoadedClip clip;
    REQUIRE_NOTHROW(clip = dataset::load_clip(f));
    const core::SmplMotion m30 = mocap::resample(clip.motion, o.fps);
    // The builder's validation windows: non-overlapping, `window` frames. A clip shorter than one window
    // (the builder writes none for it) is taken whole, as long as it is a legal window (>= 9 frames).
    const int len = std::min(o.window, m30.frames());
    if (len < 9) {
      ++skipped;
      WARN("too short for features at " << o.fps << " fps: " << f.path << " (" << m30.frames() << " frames)");
      continue;
    }
    short_clips += len < o.window;
    ++clips;
    const int rows = ((len - 1) / kRowsMultiple) * kRowsMultiple;
    for (int s = 0; s + len <= m30.frames(); s += len) {
      INFO("window at frame " << s);
      core::JointSeq w(len, core::kBodyJoints);
      for (int t = 0; t < len; ++t)
        for (int j = 0; j < core::kBodyJoints; ++j) w.at(t, j) = m30.joints.at(s + t, j);
      const features::Extraction ex = extractor.extract(w);
      REQUIRE(ex.features.rows == len - 1);
      bool finite = true;
      for (float v : ex.features.data) finite &= std::isfinite(v);
      REQUIRE(finite);  // the builder silently drops a window that is not

      // Yaw rate: f0[t] is half the heading change from row t to t+1. Its arcsin of (r[t+1] r[t]^-1).y loses
      // the sign where the heading crosses the back direction (+-180 deg from frame 0's facing): r has
      // w >= 0 on both sides, so the product has w < 0 (HumanML3D issue #156, kept by the reference
      // data). Every row must be exact, or be that flip; the flip is undone to show it is the only error.
      features::FeatureSeq fixed(rows);  // starts as what features.f32 holds; flips are undone in place
      std::copy(ex.features.data.begin(), ex.features.data.begin() + static_cast<long>(rows) * features::kFeatureDim,
                fixed.data.begin());
      const features::FeatureSeq stored = fixed;
      int flips = 0;
      double a_prev = ric_heading_rad(ex.features, ex.canonical.joints, 0);
      for (int t = 0; t + 1 < rows; ++t) {  // f0 of the last row feeds no recovered frame
        const double a_next = ric_heading_rad(ex.features, ex.canonical.joints, t + 1);
        const double half = wrap_pi(a_next - a_prev) / 2, f0 = fixed.at(t, 0);
        const bool across_back = std::abs(a_next - a_prev) > M_PI;
        a_prev = a_next;
        if (std::abs(f0 - half) < 1e-5) continue;
        INFO("row " << t << ": f0 " << f0 << ", half the heading change " << half);
        REQUIRE(across_back);
        REQUIRE(std::abs(f0 + half) < 1e-5);
        fixed.at(t, 0) = -f0;
        ++flips;
      }
      flipped_rows += flips;
      flipped_windows += flips > 0;

      const auto [mean_m, max_m] = joint_error_m(features::recover_from_ric(fixed), ex.canonical.joints, rows);
      const double mpjpe_mm = 1000 * mean_m;
      INFO("MPJPE " << mpjpe_mm << " mm, max " << 1000 * max_m << " mm (" << flips << " f0 flips undone)");
      CHECK(mpjpe_mm < 1.0);
      const double stored_mm =
          1000 * joint_error_m(features::recover_from_ric(stored), ex.canonical.joints, rows).first;
      if (flips == 0) CHECK(stored_mm == mpjpe_mm);
      if (flips > 0) {
        char line[64];
        std::snprintf(line, sizeof line, " @ %d: %d flip(s), %.1f mm", s, flips, stored_mm);
        flipped.push_back(fs::path(f.path).filename().string() + line);
      }
      worst_stored.add(stored_mm, f.path, s);
      sum_mm += mpjpe_mm;
      ++windows;
      frames += rows;
      worst_max_mm = std::max(worst_max_mm, 1000 * max_m);
      worst.add(mpjpe_mm, f.path, s);
    }
  }
  std::printf(
      "feature round trip: %d clips (%d shorter than one window, taken whole; %d skipped as too short), "
      "%ld windows, %ld frames at %.0f fps, %.1f s\n"
      "  joints -> features -> recover_from_ric: mean MPJPE %.2e mm, worst %.2e mm in %s (window at frame %d), "
      "largest single joint error %.2e mm\n"
      "  as stored (features.f32): %d windows carry %d f0 sign flips (HumanML3D #156); worst %.1f mm in %s "
      "(window at frame %d)\n",
      clips, short_clips, skipped, windows, frames, o.fps, seconds_since(t0), sum_mm / std::max(1L, windows), worst.mm,
      worst.clip.c_str(), worst.start, worst_max_mm, flipped_windows, flipped_rows, worst_stored.mm,
      worst_stored.clip.c_str(), worst_stored.start);
  for (const auto& l : flipped) std::printf("    %s\n", l.c_str());
  WARN("feature round trip on " << clips << " clips (" << skipped << " skipped as too short), " << windows
                                << " windows: worst MPJPE " << worst.mm << " mm (" << worst.clip << ", window at frame "
                                << worst.start << ") with the f0 flips of " << flipped_windows
                                << " windows undone; as stored, worst " << worst_stored.mm << " mm");
  CHECK(clips == static_cast<int>(files.size()) - skipped);
  CHECK(flipped_windows * 10 < windows);  // a turn past the back within a window is rare; many would be a new bug
}

TEST_CASE("CMU 07_03: the synthetic wrist IMU against an independent second difference and the forearm",
          "[dataset][data][imu]") {
  const auto data = test::unpacked_data_or_skip();
  if (!data) return;
  const auto t0 = std::chrono::steady_clock::now();
  const std::string amc = *data + "/cmu-amc/fixtures/07/07_03.amc";
  REQUIRE(fs::exists(amc));
  const auto files = dataset::discover_sources({amc}, nullptr);
  REQUIRE(files.size() == 1);
  REQUIRE(files[0].trial == "cmu:07_03");
  const dataset::LoadedClip clip = dataset::load_clip(files[0]);
  REQUIRE(clip.motion.fps == 120.0);

  // The builder's steps (builder.cpp process_clip): synthesis at the source rate, then both resampled.
  const dataset::BuildOptions o;
  const imu::ImuTracks clean = imu::synthesize(clip.motion);
  const core::SmplMotion m30 = mocap::resample(clip.motion, o.fps);
  const imu::ImuTracks imu30 = imu::resample(clean, o.fps);
  REQUIRE(imu30.frames == m30.frames());
  const int T = m30.frames();
  REQUIRE(T > 100);
  const auto& lw = imu30[core::ImuLocation::LW];

  std::vector<Vec3> p(T);
  for (int t = 0; t < T; ++t) {
    p[t] = lw_site(m30.joints.at(t, core::kLElbow), m30.joints.at(t, core::kLWrist), m30.rot(t, core::kLElbow));
  }
  const double h = 1.0 / o.fps;

  SECTION("free acceleration of LW") {
    // Frames whose 120 Hz source frame 4k has the full +-8 frame stencil, and room for a +-3 frame difference.
    std::vector<Vec3> synth, fd1, fd2, fd3;
    for (int k = 3; k <= T - 4; ++k) {
      REQUIRE(lw.valid[k]);
      synth.push_back(lw.acc_world_mps2[k]);
      fd1.push_back((p[k - 1] - 2.0 * p[k] + p[k + 1]) / (h * h));
      fd2.push_back((p[k - 2] - 2.0 * p[k] + p[k + 2]) / (4.0 * h * h));
      fd3.push_back((p[k - 3] - 2.0 * p[k] + p[k + 3]) / (9.0 * h * h));
    }
    // Same span as the synthesis (1/15 s): the 30 Hz instants are source frames 4k, so the resampled synthesis
    // must equal the documented stencil of the documented site, recomputed here, up to rounding.
    double same_span_max = 0;
    for (size_t i = 0; i < synth.size(); ++i) same_span_max = std::max(same_span_max, (synth[i] - fd2[i]).norm());
    // An independent step of 1/10 s. For a component at f Hz a step-h second difference returns
    // sinc^2(pi f h) of the acceleration: 1/15 s and 1/10 s keep 0.96 / 0.90 at 2 Hz, 0.88 / 0.74 at 3 Hz and
    // 0.79 / 0.57 at 4 Hz, so over the band of a walk's wrist (arm swing at the ~1 Hz stride, its harmonics,
    // the heel-strike transients above) they differ by some 6-30% of the amplitude: about 20% of the
    // signal RMS is expected; tolerance 30%, correlation 0.95. A shorter step cannot be used on real mocap:
    // a 1/30 s step amplifies the markers' ~1 mm jitter 4x more than 1/15 s does (printed, corr ~0.77).
    const double corr = correlation(synth, fd3);
    const double rms_ref = rms(fd3), rms_err = rms_diff(synth, fd3);
    std::printf(
        "07_03 LW free acceleration, %zu frames at 30 Hz (synth RMS %.3f m/s^2): same 1/15 s span max diff "
        "%.2e m/s^2; vs 1/10 s second difference corr %.4f, RMS error %.3f m/s^2 (%.1f%% of its RMS %.3f); "
        "vs 1/30 s: corr %.4f, RMS error %.3f (its RMS %.3f, jitter)\n",
        synth.size(), rms(synth), same_span_max, corr, rms_err, 100 * rms_err / rms_ref, rms_ref,
        correlation(synth, fd1), rms_diff(synth, fd1), rms(fd1));
    CHECK(rms(synth) > 2.0);  // the wrist really accelerates in a walk, so the comparison means something
    CHECK(same_span_max < 1e-6);
    CHECK(corr > 0.95);
    CHECK(rms_err < 0.30 * rms_ref);
  }

  SECTION("the dataset's windows: LW orientation along the forearm, acceleration as synthesised") {
    // The real builder on this one clip. 07_03 is 3.5 s: windows of 60 frames every 30; cmu-07 is an evaluation
    // subject, and a build needs training windows, so here nothing is held out.
    const auto out = test::temp_dir("dataset_shared_0703");
    dataset::BuildOptions b;
    b.inputs = {amc};
    b.out_dir = out.string();
    b.window = 60;
    b.stride = 30;
    b.noise = false;
    b.mirror = false;
    b.split.val_subjects.clear();
    b.threads = 1;
    const auto sum = dataset::build_dataset(b);
    REQUIRE(sum.clips == 1);
    const auto d = dataset::load_dataset(out.string());
    REQUIRE(d.train.windows == 2);
    const int lw_i = core::index_of(core::ImuLocation::LW);
    const Vec3 rest_dir = core::kSmplRestOffsets[core::kLWrist].normalized();  // the forearm in the bone frame
    double sum_deg = 0, max_deg = 0, acc_norm_err = 0;
    int n = 0;
    std::vector<Vec3> win_acc, win_fd;  // the stored acceleration vs a difference of the stored joints
    for (int64_t w = 0; w < d.train.windows; ++w) {
      const float* J = d.train.window_joints(w);
      const float* I = d.train.window_imu(w, false);
      const int start = d.train.start[w];
      auto joint = [&](int t, int j) {
        const float* q = J + (static_cast<size_t>(t) * dataset::kJoints + j) * 3;
        return Vec3(q[0], q[1], q[2]);
      };
      auto sensor = [&](int t) {
        return I + (static_cast<size_t>(t) * dataset::kImuLocations + lw_i) * dataset::kImuValues;
      };
      auto sensor_R = [&](int t) {
        Mat3 R;
        for (int r = 0; r < 3; ++r)
          for (int c = 0; c < 3; ++c) R(r, c) = sensor(t)[3 + 3 * r + c];
        return R;
      };
      auto sensor_acc = [&](int t) { return Vec3(sensor(t)[0], sensor(t)[1], sensor(t)[2]); };
      for (int t = 0; t < d.train.frames; ++t) {
        // joints.f32 is on the uniform skeleton, which keeps every bone's direction (humanml3d.md §3.1).
        const Vec3 forearm = joint(t, core::kLWrist) - joint(t, core::kLElbow);
        const double a = angle_deg(sensor_R(t) * rest_dir, forearm);
        sum_deg += a;
        max_deg = std::max(max_deg, a);
        ++n;
        // The window alignment is a yaw: it keeps the magnitude of what the synthesis produced.
        acc_norm_err = std::max(acc_norm_err, std::abs(sensor_acc(t).norm() - lw.acc_world_mps2[start + t].norm()));
      }
      auto site = [&](int u) { return lw_site(joint(u, core::kLElbow), joint(u, core::kLWrist), sensor_R(u)); };
      for (int t = 2; t + 2 < d.train.frames; ++t) {
        win_acc.push_back(sensor_acc(t));
        win_fd.push_back((site(t - 2) - 2.0 * site(t) + site(t + 2)) / (4.0 * h * h));
      }
    }
    const double mean_deg = sum_deg / n;
    std::printf(
        "07_03 dataset: %lld windows x %d frames: LW axis vs the forearm of joints.f32 mean %.2e deg, max "
        "%.2e deg; |acc| vs the synthesis max diff %.2e m/s^2\n",
        static_cast<long long>(d.train.windows), d.train.frames, mean_deg, max_deg, acc_norm_err);
    // joints.f32 is on the uniform (HumanML3D target) skeleton, whose bone lengths and root-path scale are not
    // the subject's; imu.f32 is the subject's. Printed only: how far the two disagree at the synthesis' span.
    std::printf(
        "07_03 dataset: LW acc of imu.f32 vs the 1/15 s difference of the same site on joints.f32: "
        "corr %.4f, RMS error %.3f m/s^2 (its RMS %.3f, imu.f32 RMS %.3f)\n",
        correlation(win_acc, win_fd), rms_diff(win_acc, win_fd), rms(win_fd), rms(win_acc));
    CHECK(mean_deg < 1.0);
    CHECK(max_deg < 3.0);
    CHECK(acc_norm_err < 1e-4);  // float32 storage
    fs::remove_all(out);
  }
  std::printf("07_03 IMU checks: %.1f s\n", seconds_since(t0));
}
