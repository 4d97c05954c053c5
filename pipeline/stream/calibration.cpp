// Calibration: solving device world -> model world and the mountings from a held pose; applying them.
#include "pipeline/stream/calibration.h"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <stdexcept>
#include <string>

#include "pipeline/core/skeleton.h"

namespace ego4o::stream {

namespace {

std::string loc_code(int loc) { return std::string(core::kImuLocationCodes[loc]); }

double deg(double rad) { return rad * 180.0 / std::numbers::pi; }

// Azimuth of a direction on the floor, measured from +Z towards +X (so rot_y(a) turns +Z to azimuth a).
double azimuth(const Vec3& v) { return std::atan2(v.x(), v.z()); }

}  // namespace

std::array<Mat3, core::kNumImuLocations> CalibrationConfig::identity_pose() {
  std::array<Mat3, core::kNumImuLocations> a;
  a.fill(Mat3::Identity());
  return a;
}

std::array<Vec3, core::kNumImuLocations> CalibrationConfig::all_axes(const Vec3& v) {
  std::array<Vec3, core::kNumImuLocations> a;
  a.fill(v);
  return a;
}

void CalibrationConfig::validate() const {
  auto fail = [](const std::string& field, const std::string& what) {
    throw std::invalid_argument("CalibrationConfig." + field + ": " + what);
  };
  stillness.validate();
  if (!(timeout_s > 0.0)) fail("timeout_s", "must be > 0");
  for (int i = 0; i < core::kNumImuLocations; ++i) {
    const Mat3& R = R_world_bone_pose[i];
    if (!R.allFinite() || (R.transpose() * R - Mat3::Identity()).norm() > 1e-4 || R.determinant() < 0) {
      fail("R_world_bone_pose[" + loc_code(i) + "]", "is not a rotation");
    }
    if (!forward_axis_sensor[i].allFinite() || forward_axis_sensor[i].norm() < 1e-6) {
      fail("forward_axis_sensor[" + loc_code(i) + "]", "must be a non-zero vector");
    }
  }
  if (device_world_up && (!device_world_up->allFinite() || device_world_up->norm() < 1e-6)) {
    fail("device_world_up", "must be a non-zero vector");
  }
  if (!(gravity_mps2 > 0.0)) fail("gravity_mps2", "must be > 0");
  if (!(snap_up_to_axis_deg >= 0.0 && snap_up_to_axis_deg < 45.0)) fail("snap_up_to_axis_deg", "must be in [0, 45)");
}

std::array<Mat3, core::kNumImuLocations> calibration_pose_bones(const std::vector<Mat3>& R_parent_joint) {
  if (R_parent_joint.size() != static_cast<size_t>(core::kBodyJoints) &&
      R_parent_joint.size() != static_cast<size_t>(core::kSmplJoints)) {
    throw std::invalid_argument("calibration_pose_bones: expected 22 or 24 local rotations, got " +
                                std::to_string(R_parent_joint.size()));
  }
  const auto fk = core::smpl_forward_kinematics(R_parent_joint, Vec3::Zero());
  std::array<Mat3, core::kNumImuLocations> out;
  for (int i = 0; i < core::kNumImuLocations; ++i) out[i] = fk.R_world_bone[core::kImuBoneJoint[i]];
  return out;
}

core::ImuMask CalibratedFrame::present_mask() const {
  core::ImuMask m = 0;
  for (int i = 0; i < core::kNumImuLocations; ++i) {
    if (imus[i].present) m |= 1u << i;
  }
  return m;
}

core::ImuMask Calibration::calibrated_mask() const {
  core::ImuMask m = 0;
  for (int i = 0; i < core::kNumImuLocations; ++i) {
    if (sensors_[i].calibrated) m |= 1u << i;
  }
  return m;
}

Calibration::Result Calibration::solve(const std::array<StillMean, core::kNumImuLocations>& means,
                                       const CalibrationConfig& cfg, int64_t t_ns) {
  cfg.validate();
  Result res;
  auto fail = [&](std::string what) {
    res.error = std::move(what);
    return res;
  };
  std::array<Mat3, core::kNumImuLocations> R_GS;
  int first = -1;
  for (int i = 0; i < core::kNumImuLocations; ++i) {
    if (!means[i].valid) continue;
    R_GS[i] = core::quat_to_matrix(means[i].q_world_sensor.normalized());
    if (first < 0) first = i;
  }
  if (first < 0) return fail("no sensor was still with an orientation");

  // Up of the device world: gravity seen by every sensor that reports specific force. At rest
  // f_S = R_G_S^T * up_G * g, so R_G_S * f_S points up in the device world.
  Vec3 up_G = Vec3::Zero();
  if (cfg.device_world_up) {
    up_G = cfg.device_world_up->normalized();
  } else {
    std::array<Vec3, core::kNumImuLocations> ups;
    int n = 0;
    for (int i = 0; i < core::kNumImuLocations; ++i) {
      if (!means[i].valid || !means[i].acc_includes_gravity) continue;
      const double f = means[i].acc_mps2.norm();
      if (std::abs(f - cfg.gravity_mps2) > 0.25 * cfg.gravity_mps2) {
        return fail("sensor " + loc_code(i) + " reads " + std::to_string(f) + " m/s² at rest, not gravity (" +
                    std::to_string(cfg.gravity_mps2) + "): wrong units or not still");
      }
      ups[i] = (R_GS[i] * means[i].acc_mps2).normalized();
      up_G += ups[i];
      ++n;
    }
    if (n == 0) {
      return fail("no sensor reports gravity (all send free acceleration): set device_world_up");
    }
    up_G.normalize();
    const double snap_cos = std::cos(cfg.snap_up_to_axis_deg * std::numbers::pi / 180.0);
    for (int axis = 0; axis < 3 && cfg.snap_up_to_axis_deg > 0.0; ++axis) {
      if (std::abs(up_G(axis)) >= snap_cos) {
        const double sign = up_G(axis) > 0 ? 1.0 : -1.0;
        up_G = Vec3::Zero();
        up_G(axis) = sign;
        break;
      }
    }
    for (int i = 0; i < core::kNumImuLocations; ++i) {
      if (!means[i].valid || !means[i].acc_includes_gravity) continue;
      const double a = std::acos(std::clamp(ups[i].dot(up_G), -1.0, 1.0));
      if (a > 10.0 * std::numbers::pi / 180.0) {
        return fail("sensor " + loc_code(i) + " sees up " + std::to_string(deg(a)) +
                    " deg away from the others: the sensors do not share one device world");
      }
    }
  }
  const Mat3 R_level = core::quat_to_matrix(core::quat_between(up_G, Vec3::UnitY()));

  // Heading: the reference sensor's forward axis, levelled, onto its bone's forward in pose P.
  int ref = core::index_of(cfg.heading_sensor);
  if (!means[ref].valid) ref = first;
  const Vec3 h = R_level * R_GS[ref] * cfg.forward_axis_sensor[ref].normalized();
  const Vec3 d = cfg.R_world_bone_pose[ref] * Vec3::UnitZ();
  const Vec3 h_floor(h.x(), 0.0, h.z()), d_floor(d.x(), 0.0, d.z());
  if (h_floor.norm() < 0.25) {
    return fail("heading sensor " + loc_code(ref) + ": its forward axis points within 15 deg of vertical");
  }
  if (d_floor.norm() < 0.25) {
    return fail("heading sensor " + loc_code(ref) + ": its bone's forward is near vertical in the calibration pose");
  }
  const double yaw = azimuth(d_floor) - azimuth(h_floor);
  const Mat3 R_MG = core::rot_y(yaw) * R_level;

  Calibration c;
  c.heading_sensor_ = static_cast<core::ImuLocation>(ref);
  c.heading_rad_ = std::remainder(yaw, 2.0 * std::numbers::pi);
  c.gravity_mps2_ = cfg.gravity_mps2;
  c.t_ns_ = t_ns;
  const Vec3 up_M(0.0, cfg.gravity_mps2, 0.0);
  for (int i = 0; i < core::kNumImuLocations; ++i) {
    if (!means[i].valid) continue;
    SensorState& s = c.sensors_[i];
    const Mat3 R_MS = R_MG * R_GS[i];
    s.calibrated = true;
    s.sensor_id = means[i].sensor_id;
    s.R_model_device = R_MG;
    s.R_sensor_bone = core::orthonormalize(R_MS.transpose() * cfg.R_world_bone_pose[i]);
    s.acc_includes_gravity = means[i].acc_includes_gravity;
    if (cfg.remove_acc_bias) {
      if (means[i].acc_includes_gravity) {
        s.acc_bias_sensor_mps2 = means[i].acc_mps2 - R_MS.transpose() * up_M;
      } else {
        s.acc_bias_world_mps2 = means[i].acc_mps2;
      }
    }
  }
  res.calibration = c;
  return res;
}

CalibratedImu Calibration::apply_values(int loc, bool present, uint32_t sensor_id, const std::optional<Quat>& q,
                                        const Vec3& acc, bool includes_gravity) const {
  CalibratedImu out;
  if (loc < 0 || loc >= core::kNumImuLocations) return out;
  const SensorState& s = sensors_[loc];
  if (!present || !s.calibrated || s.sensor_id != sensor_id || !q) return out;
  const Mat3 R_MS = s.R_model_device * core::quat_to_matrix(q->normalized());
  out.present = true;
  out.R_world_bone = R_MS * s.R_sensor_bone;
  if (includes_gravity) {
    out.acc_world_mps2 = R_MS * (acc - s.acc_bias_sensor_mps2) - Vec3(0.0, gravity_mps2_, 0.0);
  } else {
    out.acc_world_mps2 = s.R_model_device * (acc - s.acc_bias_world_mps2);
  }
  return out;
}

CalibratedImu Calibration::apply(core::ImuLocation loc, const SensorFrame& raw) const {
  return apply_values(core::index_of(loc), raw.present, raw.sensor_id, raw.q_world_sensor, raw.acc_mps2,
                      raw.acc_includes_gravity);
}

CalibratedImu Calibration::apply(const ImuSample& raw) const {
  return apply_values(core::index_of(raw.location), true, raw.sensor_id, raw.q_world_sensor, raw.acc_mps2,
                      raw.acc_includes_gravity);
}

CalibratedFrame Calibration::apply(const ResampledFrame& raw, core::ImuMask enabled) const {
  CalibratedFrame out;
  out.index = raw.index;
  out.t_ns = raw.t_ns;
  out.newest_sample_t_ns = raw.newest_sample_t_ns();
  for (int i = 0; i < core::kNumImuLocations; ++i) {
    if (!(enabled & (1u << i))) continue;
    out.imus[i] = apply(static_cast<core::ImuLocation>(i), raw.sensors[i]);
  }
  return out;
}

Calibrator::Calibrator(CalibrationConfig cfg, int frame_rate_hz)
    : cfg_(std::move(cfg)), still_(cfg_.stillness, frame_rate_hz) {
  cfg_.validate();
  timeout_frames_ = static_cast<int64_t>(std::ceil(cfg_.timeout_s * frame_rate_hz));
}

void Calibrator::request() {
  pending_ = true;
  frames_waited_ = 0;
  still_.reset();
}

void Calibrator::cancel() {
  pending_ = false;
  still_.reset();
}

Calibrator::Event Calibrator::feed(const ResampledFrame& f) {
  Event ev;
  if (!pending_) return ev;
  ++frames_waited_;
  if (still_.feed(f)) {
    pending_ = false;
    auto res = Calibration::solve(still_.means(), cfg_, f.t_ns);
    still_.reset();
    if (!res) {
      ev.outcome = Outcome::kFailed;
      ev.message = "calibration failed: " + res.error;
      return ev;
    }
    // A sensor absent during the still window has no mounting against the new world: it is left out until
    // the next calibration, and the event names it, since it was calibrated before.
    std::string dropped;
    for (int i = 0; i < core::kNumImuLocations; ++i) {
      const auto loc = static_cast<core::ImuLocation>(i);
      if (calibration_.calibrated(loc) && !res.calibration->calibrated(loc)) dropped.append(" ").append(loc_code(i));
    }
    calibration_ = *res.calibration;
    ev.outcome = Outcome::kCalibrated;
    ev.message = "calibrated";
    for (int i = 0; i < core::kNumImuLocations; ++i) {
      if (calibration_.calibrated(static_cast<core::ImuLocation>(i))) ev.message.append(" ").append(loc_code(i));
    }
    ev.message += "; heading from " + loc_code(core::index_of(*calibration_.heading_sensor())) + ", " +
                  std::to_string(deg(calibration_.heading_rad())) + " deg";
    if (!dropped.empty()) {
      ev.message += "; no longer calibrated (absent during the still window):" + dropped;
    }
    return ev;
  }
  if (frames_waited_ >= timeout_frames_) {
    pending_ = false;
    still_.reset();
    ev.outcome = Outcome::kFailed;
    ev.message = "calibration failed: no still window of " + std::to_string(cfg_.stillness.window_s) + " s within " +
                 std::to_string(cfg_.timeout_s) + " s";
  }
  return ev;
}

}  // namespace ego4o::stream
