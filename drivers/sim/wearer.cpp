// The simulated wearer's sample generator: truth from imu::synthesize + resample, device output from imu::SensorNoise.
#include "drivers/sim/wearer.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "pipeline/imu/resample.h"
#include "pipeline/imu/rng.h"
#include "pipeline/imu/specific_force.h"
#include "pipeline/imu/synthesize.h"

namespace ego4o::drivers::sim {

namespace {

// Sub-streams of the seed beyond those SensorNoise uses internally (it mixes the location itself).
constexpr uint64_t kJitterStream = 1000;
constexpr uint64_t kGyroStream = 2000;

}  // namespace

Wearer::Sensor::Sensor(core::ImuLocation loc, uint32_t id, const SimConfig& cfg)
    : location(loc),
      sensor_id(id),
      noise(cfg.noise, cfg.seed, loc, cfg.rate_hz),
      jitter_rng(imu::mix_seed(cfg.seed, kJitterStream + core::index_of(loc))),
      gyro_rng(imu::mix_seed(cfg.seed, kGyroStream + core::index_of(loc))),
      unwrap(cfg.device_tick_bits, cfg.device_tick_hz) {}

Wearer::Wearer(const SimConfig& cfg, SimMotion motion) : cfg_(cfg) {
  cfg_.validate();
  const imu::ImuTracks at_motion_rate = imu::synthesize(motion.motion);
  truth_ = imu::resample(at_motion_rate, cfg_.rate_hz);
  clip_ticks_ = truth_.frames;
  bool seamless = false;  // looping a cyclic clip: the gyro's difference may wrap around
  if (cfg_.loop && motion.cyclic && clip_ticks_ > 1) {
    // The last sample repeats the first only when the clip's duration is a whole number of device
    // periods; otherwise keep every sample (the seam then jumps by under one period).
    const double duration_s = (motion.motion.frames() - 1) / motion.motion.fps;
    const double periods = duration_s * cfg_.rate_hz;
    if (std::abs(periods - std::round(periods)) < 1e-6) {
      --clip_ticks_;
      seamless = true;
    }
  }
  if (clip_ticks_ < 2) throw std::runtime_error(motion.motion.source + ": the motion is too short to simulate");

  R_devworld_world_ = core::rot_y(cfg_.world_yaw_deg * M_PI / 180.0);
  tick_mask_ = (cfg_.device_tick_bits >= 64) ? ~uint64_t{0} : ((uint64_t{1} << cfg_.device_tick_bits) - 1);
  jitter_max_s_ = 0.45 / cfg_.rate_hz;
  const double dt = 1.0 / cfg_.rate_hz;

  for (const core::ImuLocation loc : cfg_.locations) {
    const int s = core::index_of(loc);
    Sensor sn(loc, cfg_.sensor_id_base + static_cast<uint32_t>(s), cfg_);
    // True angular rate in the bone frame by a central difference of R_world_bone (wrapping
    // around a seamless loop; one-sided at the ends otherwise, a clip that jumps at its seam
    // would spike): omega = log(R[i-1]^T R[i+1]) / (2 dt).
    const auto& R = truth_.sensor[s].R_world_sensor;
    sn.gyro_bone_radps.resize(clip_ticks_);
    for (int64_t i = 0; i < clip_ticks_; ++i) {
      int64_t a = i - 1, b = i + 1;
      if (seamless) {
        a = (a + clip_ticks_) % clip_ticks_;
        b = b % clip_ticks_;
      } else {
        a = std::max<int64_t>(a, 0);
        b = std::min<int64_t>(b, clip_ticks_ - 1);
      }
      const int64_t steps = seamless ? 2 : (b - a);
      sn.gyro_bone_radps[i] = core::Vec3(core::matrix_to_axis_angle(R[a].transpose() * R[b]) / (steps * dt));
    }
    for (const auto& d : cfg_.dropouts) {
      if (d.location == loc) sn.dropouts.push_back(d);
    }
    std::sort(sn.dropouts.begin(), sn.dropouts.end(), [](const auto& x, const auto& y) { return x.at_s < y.at_s; });
    sensor_.push_back(std::move(sn));
    sensors_.push_back({loc, cfg_.sensor_id_base + static_cast<uint32_t>(s), cfg_.rate_hz});
  }
}

int64_t Wearer::tick_time_ns(int64_t k) const { return core::s_to_ns(static_cast<double>(k) / cfg_.rate_hz); }

int64_t Wearer::total_ticks() const {
  if (cfg_.duration_s > 0) {
    const auto n = static_cast<int64_t>(std::ceil(cfg_.duration_s * cfg_.rate_hz - 1e-9));
    return cfg_.loop ? n : std::min(n, clip_ticks_);
  }
  return cfg_.loop ? -1 : clip_ticks_;
}

bool Wearer::disconnected_at(core::ImuLocation l, double t_s) const {
  for (const auto& d : cfg_.disconnects) {
    if (d.location == l && t_s >= d.at_s && t_s < d.at_s + d.for_s) return true;
  }
  return false;
}

void Wearer::tick(int64_t k, int64_t t0_ns, const std::string& source, TickOutput& out) {
  const int64_t i = cfg_.loop ? k % clip_ticks_ : std::min(k, clip_ticks_ - 1);
  const int64_t t_ns = tick_time_ns(k);
  const double t_s = core::ns_to_s(t_ns);
  const double dt_s = k == 0 ? 0.0 : 1.0 / cfg_.rate_hz;
  const int64_t host_ns = t0_ns + t_ns;

  for (Sensor& sn : sensor_) {
    const int s = core::index_of(sn.location);
    const imu::SensorTrack& tr = truth_.sensor[s];
    // The sensor model runs on every tick, connected or not, so a disconnect window does not shift
    // the noise realisation of the samples after it (determinism per seed and schedule).
    const imu::NoisySample ns = sn.noise.step(tr.acc_world_mps2[i], tr.R_world_sensor[i], dt_s);
    const double jitter_s =
        cfg_.timestamp_jitter_ms > 0 ? sn.jitter_rng.normal() * cfg_.timestamp_jitter_ms * 1e-3 : 0.0;
    const core::Vec3 gyro_noise = cfg_.noise.enabled && cfg_.gyro_noise_radps > 0
                                      ? core::Vec3(sn.gyro_rng.normal3() * cfg_.gyro_noise_radps)
                                      : core::Vec3::Zero();

    auto event = [&](DriverEventType type, std::string text) {
      DriverEvent e;
      e.type = type;
      e.source = source;
      e.location = sn.location;
      e.sensor_id = sn.sensor_id;
      e.host_t_ns = host_ns;
      e.text = std::move(text);
      out.events.push_back(std::move(e));
    };

    // Disconnect windows: no samples, and the sequence does not advance (the sensor is off).
    const bool gone = disconnected_at(sn.location, t_s);
    if (gone) {
      if (sn.connected && sn.seen) {
        event(DriverEventType::kDisconnected, "simulated disconnect");
        ++out.disconnects;
      }
      sn.connected = false;
      continue;
    }
    if (!sn.seen) {
      event(DriverEventType::kConnected, "simulated sensor");
      sn.seen = true;
    } else if (!sn.connected) {
      event(DriverEventType::kConnected, "simulated reconnect");
      ++out.reconnects;
    }
    sn.connected = true;

    const uint64_t seq = sn.seq++;
    // Scheduled dropouts, then the noise model's own losses: the sequence number skips them.
    while (sn.next_dropout < sn.dropouts.size() && t_s >= sn.dropouts[sn.next_dropout].at_s) {
      sn.dropout_left += sn.dropouts[sn.next_dropout].samples;
      ++sn.next_dropout;
    }
    if (sn.dropout_left > 0) {
      --sn.dropout_left;
      ++out.drops;
      continue;
    }
    if (!ns.valid) {
      ++out.drops;
      continue;
    }

    stream::ImuSample smp;
    smp.location = sn.location;
    smp.sensor_id = sn.sensor_id;
    smp.seq = seq;
    // The device stamps its tick counter (rolling over at device_tick_bits); the driver unwraps it
    // as a real one would. The stamp error of the noise model and the transport jitter land on the
    // host stamp, the one the pipeline uses (sample.h).
    const uint64_t ticks =
        (cfg_.device_tick_start + static_cast<uint64_t>(std::llround(t_s * cfg_.device_tick_hz))) & tick_mask_;
    const auto u = sn.unwrap.unwrap(ticks);
    smp.device_t_ns = u.t_ns;
    if (u.out_of_order) smp.flags |= stream::kImuOutOfOrder;
    const double err_s = std::clamp(core::ns_to_s(ns.t_offset_ns) + jitter_s, -jitter_max_s_, jitter_max_s_);
    smp.host_t_ns = host_ns + core::s_to_ns(err_s);

    const core::Mat3 R_devworld_sensor = R_devworld_world_ * ns.R_world_sensor;
    smp.q_world_sensor = core::matrix_to_quat(R_devworld_sensor);
    if (cfg_.acc == AccOutput::kSpecificForce) {
      smp.acc_mps2 = ns.f_sensor_mps2;
      smp.acc_includes_gravity = true;
    } else {
      smp.acc_mps2 = R_devworld_world_ * ns.acc_world_mps2;
      smp.acc_includes_gravity = false;
    }
    if (cfg_.gyro) {
      // The gyro measures the true rate of the sensor body: the bone's, turned by the mounting.
      const core::Mat3 R_bone_sensor = cfg_.noise.enabled ? sn.noise.draw().R_bone_sensor : core::Mat3::Identity();
      smp.gyro_radps = core::Vec3(R_bone_sensor.transpose() * sn.gyro_bone_radps[i] + gyro_noise);
    }
    smp.flags |= stream::kImuSynthetic;
    out.samples.push_back(smp);
  }
}

}  // namespace ego4o::drivers::sim
