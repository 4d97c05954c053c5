// Real-sensor calibration: device world -> model world, per-sensor mounting, heading, and applying them.
#pragma once

#include <array>
#include <optional>
#include <string>
#include <vector>

#include "pipeline/core/imu_location.h"
#include "pipeline/core/rotation.h"
#include "pipeline/stream/resampler.h"
#include "pipeline/stream/stillness.h"

namespace ego4o::stream {

using core::Mat3;

// The calibration pose and what is known about the sensors (imu-synthesis.md §5, conventions.md
// "Calibration of real sensors").
struct CalibrationConfig {
  StillnessConfig stillness;
  double timeout_s = 30.0;  // a requested calibration fails if no still window comes in this time

  // Global bone rotations R_world_bone of the held pose P for each location's bone (joints
  // core::kImuBoneJoint). Identity for every bone = the T-pose (TransPose/MobilePoser); other
  // poses (N-pose, I-pose) from local rotations with calibration_pose_bones().
  std::array<Mat3, core::kNumImuLocations> R_world_bone_pose = identity_pose();

  // Heading: the subject faces +Z in the model world at calibration. It is read from one sensor
  // whose axis `forward_axis_sensor[loc]` points along its bone's +Z (for the head: where the face
  // looks; a headset's forward axis is fixed by its design). The head sensor by default; when it
  // is not calibrated, the first calibrated sensor in location order.
  core::ImuLocation heading_sensor = core::ImuLocation::H;
  std::array<Vec3, core::kNumImuLocations> forward_axis_sensor = all_axes(Vec3::UnitZ());

  // Up axis of the device world frame. Measured from gravity in the held pose when unset (any
  // sensor reporting specific force); required when every sensor reports free acceleration.
  std::optional<Vec3> device_world_up;
  // Fusion filters keep their world gravity-aligned along one axis (Z up for ENU, Y up, ...). A
  // measured up within this angle of a device-world axis is snapped to it, which removes the
  // accelerometer bias from the level estimate (0.1 m/s² of bias tilts a measured up by 0.6 deg).
  // 0 disables snapping (a device world with a tilted up axis).
  double snap_up_to_axis_deg = 5.0;

  bool remove_acc_bias = true;  // what the held pose reads beyond gravity is bias (TransPose's b_i)
  double gravity_mps2 = 9.81;   // conventions.md

  static std::array<Mat3, core::kNumImuLocations> identity_pose();
  static std::array<Vec3, core::kNumImuLocations> all_axes(const Vec3& v);
  void validate() const;  // throws std::invalid_argument naming the field
};

// The bone rotations R_world_bone of a pose given by SMPL local rotations (22 or 24 R_parent_joint),
// read at each location's bone, for CalibrationConfig::R_world_bone_pose.
std::array<Mat3, core::kNumImuLocations> calibration_pose_bones(const std::vector<Mat3>& R_parent_joint);

// One sensor after calibration, in the model world (Y up, the subject faced +Z at calibration).
struct CalibratedImu {
  bool present = false;  // present, calibrated, enabled and with an orientation
  Mat3 R_world_bone = Mat3::Zero();
  Vec3 acc_world_mps2 = Vec3::Zero();  // free acceleration (gravity and bias removed)
};

struct CalibratedFrame {
  int64_t index = 0;
  int64_t t_ns = 0;
  int64_t newest_sample_t_ns = 0;
  std::array<CalibratedImu, core::kNumImuLocations> imus{};
  core::ImuMask present_mask() const;
};

// Calibration state, a plain value: model world from device world (R_model_device), and per sensor
// the mounting R_sensor_bone and an accelerometer bias. With M the model world, G the device world,
// S the sensor and B its bone (R_a_b maps b to a):
//   R_M_B = R_M_G * R_G_S * R_S_B
//   a_M   = R_M_G * R_G_S * (f_S - b_S) + g_M        (specific force, g_M = (0, -g, 0))
//   a_M   = R_M_G * (a_G - b_G)                        (free acceleration in the device world)
// Solved from one held pose P: R_M_G = R_yaw * R_level, where R_level takes the measured device up
// to +Y and R_yaw turns the heading sensor's forward axis onto its bone's forward in P (projected
// on the floor); then R_S_B,i = (R_M_G R_G_S,i)^T R_M_B,i(P) (imu-synthesis.md §5, general form).
// All sensors are assumed to share one device world (fusion with a magnetometer, or one vendor
// hub); R_model_device is kept per sensor so that per-sensor worlds can be added without a change
// of interface.
class Calibration {
 public:
  struct SensorState {
    bool calibrated = false;
    uint32_t sensor_id = 0;  // the physical sensor calibrated at this location
    Mat3 R_model_device = Mat3::Identity();
    Mat3 R_sensor_bone = Mat3::Identity();
    bool acc_includes_gravity = true;          // the form seen at calibration (either form is applied)
    Vec3 acc_bias_sensor_mps2 = Vec3::Zero();  // specific-force form, sensor frame
    Vec3 acc_bias_world_mps2 = Vec3::Zero();   // free-acceleration form, device world
  };

  struct Result;  // solve()'s answer: a calibration or an error

  // Solves from the per-sensor means of a still window (StillnessDetector::means()); `t_ns` is
  // recorded as calibrated_at_ns().
  static Result solve(const std::array<StillMean, core::kNumImuLocations>& means, const CalibrationConfig& cfg,
                      int64_t t_ns = 0);

  bool calibrated(core::ImuLocation loc) const { return sensors_[core::index_of(loc)].calibrated; }
  core::ImuMask calibrated_mask() const;
  const SensorState& sensor(core::ImuLocation loc) const { return sensors_[core::index_of(loc)]; }
  std::optional<core::ImuLocation> heading_sensor() const { return heading_sensor_; }
  double heading_rad() const { return heading_rad_; }  // yaw of R_model_device about +Y
  int64_t calibrated_at_ns() const { return t_ns_; }

  // The sensor at `loc` is calibrated, and is the physical sensor that was (a spare put on in its place
  // has its own mounting and bias: it counts as uncalibrated until the next calibration).
  bool calibrated_for(core::ImuLocation loc, uint32_t sensor_id) const {
    const auto& s = sensors_[core::index_of(loc)];
    return s.calibrated && s.sensor_id == sensor_id;
  }

  // Calibrates one raw (resampled, device-frame) value; not present when the sensor is absent,
  // uncalibrated (calibrated_for) or has no orientation.
  CalibratedImu apply(core::ImuLocation loc, const SensorFrame& raw) const;
  CalibratedImu apply(const ImuSample& raw) const;
  // A whole frame; sensors outside `enabled` (the control API's active set) are absent.
  CalibratedFrame apply(const ResampledFrame& raw, core::ImuMask enabled = core::kAllImus) const;

 private:
  CalibratedImu apply_values(int loc, bool present, uint32_t sensor_id, const std::optional<Quat>& q, const Vec3& acc,
                             bool includes_gravity) const;

  std::array<SensorState, core::kNumImuLocations> sensors_{};
  std::optional<core::ImuLocation> heading_sensor_;
  double heading_rad_ = 0.0;
  double gravity_mps2_ = 9.81;
  int64_t t_ns_ = 0;
};

struct Calibration::Result {
  std::optional<Calibration> calibration;
  std::string error;  // empty on success
  explicit operator bool() const { return calibration.has_value(); }
};

// The re-calibration state machine around StillnessDetector and Calibration::solve: request() (the
// control API's `calibrate`) starts waiting for a still window of the configured pose; the
// previous calibration stays in use until the new one succeeds.
class Calibrator {
 public:
  explicit Calibrator(CalibrationConfig cfg = {}, int frame_rate_hz = 30);

  enum class Outcome { kNone, kCalibrated, kFailed };
  struct Event {
    Outcome outcome = Outcome::kNone;
    std::string message;  // the error of kFailed, a summary of kCalibrated
  };

  void request();  // restarts a pending request
  void cancel();
  // Feed every resampled frame (cheap when no calibration is pending).
  Event feed(const ResampledFrame& f);

  bool pending() const { return pending_; }
  double progress() const { return pending_ ? still_.progress() : 0.0; }
  const Calibration& calibration() const { return calibration_; }
  bool has_calibration() const { return calibration_.calibrated_mask() != 0; }
  // Installs a calibration directly (tests, or one saved from an earlier session).
  void set_calibration(const Calibration& c) { calibration_ = c; }

 private:
  CalibrationConfig cfg_;
  StillnessDetector still_;
  Calibration calibration_;
  bool pending_ = false;
  int64_t frames_waited_ = 0;
  int64_t timeout_frames_ = 0;  // counted in frames, so that a replay times out where the live run did
};

}  // namespace ego4o::stream
