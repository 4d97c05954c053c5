// Building Pose/ImuFrame/Event messages, JSON by protobuf reflection, and tap's text summaries.
#include "daemon/runtime/messages.h"

#include <fmt/format.h>
#include <google/protobuf/descriptor.h>
#include <google/protobuf/reflection.h>

#include "daemon/runtime/config_map.h"
#include "pipeline/core/skeleton.h"
#include "pipeline/core/utf8.h"

namespace ego4o::runtime {

namespace gp = google::protobuf;

v1::ImuLocation to_wire(core::ImuLocation l) { return static_cast<v1::ImuLocation>(core::slot_of(l)); }

namespace {

void set_vec(v1::Vec3* out, const core::Vec3& v) {
  out->set_x(static_cast<float>(v.x()));
  out->set_y(static_cast<float>(v.y()));
  out->set_z(static_cast<float>(v.z()));
}

void set_quat(v1::Quaternion* out, const core::Quat& q) {
  out->set_w(static_cast<float>(q.w()));
  out->set_x(static_cast<float>(q.x()));
  out->set_y(static_cast<float>(q.y()));
  out->set_z(static_cast<float>(q.z()));
}

void add_quat(v1::Pose& p, const core::Quat& q) {
  p.add_local_quat_wxyz(static_cast<float>(q.w()));
  p.add_local_quat_wxyz(static_cast<float>(q.x()));
  p.add_local_quat_wxyz(static_cast<float>(q.y()));
  p.add_local_quat_wxyz(static_cast<float>(q.z()));
}

}  // namespace

v1::Pose to_pose_message(const stream::PoseFrame& f, int num_joints, bool text_used) {
  v1::Pose p;
  p.set_t_ns(f.t_ns);
  p.set_frame_index(f.frame_index);
  p.set_frame_t_ns(f.frame_t_ns);
  p.set_num_joints(static_cast<uint32_t>(num_joints));
  p.mutable_local_quat_wxyz()->Reserve(num_joints * 4);
  for (int j = 0; j < core::kBodyJoints; ++j) add_quat(p, f.q_local[j]);
  if (num_joints == core::kSmplJoints) {
    add_quat(p, f.q_local[core::kLWrist]);
    add_quat(p, f.q_local[core::kRWrist]);
  }
  set_vec(p.mutable_root_translation_m(), f.root_m);
  p.mutable_joint_positions_m()->Reserve(core::kBodyJoints * 3);
  for (const auto& x : f.p_world_m) {
    for (int i = 0; i < 3; ++i) p.add_joint_positions_m(static_cast<float>(x(i)));
  }
  p.set_active_sensors(f.active);
  uint32_t modalities = f.active ? v1::MODALITY_IMU : 0;
  if (text_used) modalities |= v1::MODALITY_TEXT;
  p.set_active_modalities(modalities);
  p.set_confidence(f.confidence);
  return p;
}

v1::ImuFrame to_imu_message(const stream::ResampledFrame& raw, const stream::CalibratedFrame& cal) {
  v1::ImuFrame m;
  m.set_t_ns(raw.newest_sample_t_ns());
  m.set_frame_index(raw.index);
  m.set_frame_t_ns(raw.t_ns);
  m.set_present_sensors(cal.present_mask());
  for (int i = 0; i < core::kNumImuLocations; ++i) {
    const auto& r = raw.sensors[i];
    if (!r.present) continue;
    auto* x = m.add_readings();
    x->set_location(to_wire(static_cast<core::ImuLocation>(i)));
    x->set_sensor_id(r.sensor_id);
    x->set_present(cal.imus[i].present);
    if (cal.imus[i].present) {
      set_vec(x->mutable_acc_world_mps2(), cal.imus[i].acc_world_mps2);
      set_quat(x->mutable_q_world_bone(), core::matrix_to_quat(cal.imus[i].R_world_bone));
    }
    set_vec(x->mutable_raw_acc_mps2(), r.acc_mps2);
    x->set_raw_acc_includes_gravity(r.acc_includes_gravity);
    if (r.q_world_sensor) set_quat(x->mutable_raw_q_world_sensor(), *r.q_world_sensor);
  }
  return m;
}

v1::Event make_event(v1::EventKind kind, int64_t t_ns, std::string message, std::optional<core::ImuLocation> location) {
  v1::Event e;
  e.set_t_ns(t_ns);
  e.set_kind(kind);
  e.set_message(core::to_valid_utf8(message));  // driver texts hold file paths and foreign bytes
  if (location) e.set_location(to_wire(*location));
  return e;
}

namespace {

nlohmann::json scalar(const gp::Message& m, const gp::Reflection* r, const gp::FieldDescriptor* f, int index) {
  const bool rep = f->is_repeated();
  switch (f->cpp_type()) {
    case gp::FieldDescriptor::CPPTYPE_INT32:
      return rep ? r->GetRepeatedInt32(m, f, index) : r->GetInt32(m, f);
    case gp::FieldDescriptor::CPPTYPE_INT64:
      return rep ? r->GetRepeatedInt64(m, f, index) : r->GetInt64(m, f);
    case gp::FieldDescriptor::CPPTYPE_UINT32:
      return rep ? r->GetRepeatedUInt32(m, f, index) : r->GetUInt32(m, f);
    case gp::FieldDescriptor::CPPTYPE_UINT64:
      return rep ? r->GetRepeatedUInt64(m, f, index) : r->GetUInt64(m, f);
    case gp::FieldDescriptor::CPPTYPE_DOUBLE:
      return rep ? r->GetRepeatedDouble(m, f, index) : r->GetDouble(m, f);
    case gp::FieldDescriptor::CPPTYPE_FLOAT:
      return rep ? r->GetRepeatedFloat(m, f, index) : r->GetFloat(m, f);
    case gp::FieldDescriptor::CPPTYPE_BOOL:
      return rep ? r->GetRepeatedBool(m, f, index) : r->GetBool(m, f);
    case gp::FieldDescriptor::CPPTYPE_STRING:
      return rep ? r->GetRepeatedString(m, f, index) : r->GetString(m, f);
    case gp::FieldDescriptor::CPPTYPE_ENUM: {
      const int v = rep ? r->GetRepeatedEnumValue(m, f, index) : r->GetEnumValue(m, f);
      const auto* ev = f->enum_type()->FindValueByNumber(v);
      return ev ? nlohmann::json(ev->name()) : nlohmann::json(v);  // unknown values stay numbers
    }
    case gp::FieldDescriptor::CPPTYPE_MESSAGE:
      return message_to_json(rep ? r->GetRepeatedMessage(m, f, index) : r->GetMessage(m, f));
  }
  return nullptr;
}

}  // namespace

nlohmann::json message_to_json(const gp::Message& m) {
  nlohmann::json j = nlohmann::json::object();
  const gp::Descriptor* d = m.GetDescriptor();
  const gp::Reflection* r = m.GetReflection();
  for (int i = 0; i < d->field_count(); ++i) {
    const gp::FieldDescriptor* f = d->field(i);
    if (f->is_repeated()) {
      auto arr = nlohmann::json::array();
      const int n = r->FieldSize(m, f);
      for (int k = 0; k < n; ++k) arr.push_back(scalar(m, r, f, k));
      j[f->name()] = std::move(arr);
    } else if (f->cpp_type() == gp::FieldDescriptor::CPPTYPE_MESSAGE && !r->HasField(m, f)) {
      continue;  // unset sub-message (e.g. an unset oneof member)
    } else {
      j[f->name()] = scalar(m, r, f, 0);
    }
  }
  return j;
}

namespace {

std::string xyz(const google::protobuf::RepeatedField<float>& p, int joint) {
  if (p.size() < (joint + 1) * 3) return "(-)";
  return fmt::format("({:+.3f},{:+.3f},{:+.3f})", p[joint * 3], p[joint * 3 + 1], p[joint * 3 + 2]);
}

std::string mask_text(uint32_t m) {
  const std::string s = codes_of_mask(m);
  return s.empty() ? "-" : s;
}

}  // namespace

std::string pose_summary(const v1::Pose& p) {
  return fmt::format(
      "pose seq={} t={:.3f}s frame={} active={} root=({:+.3f},{:+.3f},{:+.3f}) head={} lwrist={} rwrist={} "
      "lfoot={} rfoot={} conf={:.2f}",
      p.seq(), static_cast<double>(p.t_ns()) * 1e-9, p.frame_index(), mask_text(p.active_sensors()),
      p.root_translation_m().x(), p.root_translation_m().y(), p.root_translation_m().z(),
      xyz(p.joint_positions_m(), core::kHead), xyz(p.joint_positions_m(), core::kLWrist),
      xyz(p.joint_positions_m(), core::kRWrist), xyz(p.joint_positions_m(), core::kLFoot),
      xyz(p.joint_positions_m(), core::kRFoot), p.confidence());
}

// "LW" for IMU_LOCATION_LW; the number for a value this build does not know (a newer daemon may add
// locations, which the additive versioning rules allow).
static std::string location_text(v1::ImuLocation l) {
  const std::string name = v1::ImuLocation_Name(l);
  const std::string prefix = "IMU_LOCATION_";
  if (name.size() > prefix.size() && name.compare(0, prefix.size(), prefix) == 0) return name.substr(prefix.size());
  return std::to_string(static_cast<int>(l));
}

std::string status_summary(const v1::Status& s) {
  std::string out = fmt::format(
      "status seq={} up={:.1f}s v{} {} active={} enabled={} calibration={} ({:.0f}%) poses={} publish_drops={} "
      "latency p50={:.1f} p99={:.1f} ms (n={}) model p50={:.1f} p99={:.1f} ms",
      s.seq(), s.uptime_s(), s.protocol_version(), s.daemon_version(), mask_text(s.active_sensors()),
      mask_text(s.enabled_sensors()), v1::CalibrationState_Name(s.calibration()), s.calibration_progress() * 100.0f,
      s.poses_published(), s.publish_drops(), s.latency().p50_ms(), s.latency().p99_ms(), s.latency().count(),
      s.model_latency().p50_ms(), s.model_latency().p99_ms());
  for (const auto& x : s.sensors()) {
    out += fmt::format(
        "\n  {:<3} id={} {} {} rate={:.1f}Hz samples={} ring_drops={} seq_gaps={} reordered={} duplicates={} late={} "
        "age={:.0f}ms",
        location_text(x.location()), x.sensor_id(), x.driver(),
        x.present() ? (x.calibrated() ? "present,calibrated" : "present") : "absent", x.rate_hz(), x.samples(),
        x.ring_drops(), x.seq_gaps(), x.seq_reordered(), x.seq_duplicates(), x.late(), x.last_sample_age_ms());
  }
  if (s.recording().active()) {
    out += fmt::format("\n  recording {} records={} bytes={}", s.recording().path(), s.recording().records(),
                       s.recording().bytes());
  }
  for (const auto& e : s.errors()) {
    if (e.count() > 0) out += fmt::format("\n  error {}={}", e.kind(), e.count());
  }
  return out;
}

std::string event_summary(const v1::Event& e) {
  std::string kind = v1::EventKind_Name(e.kind());
  if (kind.empty()) kind = std::to_string(static_cast<int>(e.kind()));
  return fmt::format("event seq={} t={:.3f}s {} {}", e.seq(), static_cast<double>(e.t_ns()) * 1e-9, kind, e.message());
}

std::string imu_summary(const v1::ImuFrame& f) {
  std::string out =
      fmt::format("imu seq={} frame={} present={}", f.seq(), f.frame_index(), mask_text(f.present_sensors()));
  for (const auto& r : f.readings()) {
    out += fmt::format(" {}:acc=({:+.2f},{:+.2f},{:+.2f})", location_text(r.location()), r.acc_world_mps2().x(),
                       r.acc_world_mps2().y(), r.acc_world_mps2().z());
  }
  return out;
}

}  // namespace ego4o::runtime
