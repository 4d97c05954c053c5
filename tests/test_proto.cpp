// Wire schema: round trips of every message, the control oneof, and a frozen table of field numbers.
#include <catch2/catch.hpp>

#include <google/protobuf/descriptor.h>

#include <map>
#include <string>

#include "proto/ego4o.pb.h"
#include "proto/topics.h"

using namespace ego4o;

TEST_CASE("a pose survives serialization", "[proto]") {
  v1::Pose p;
  p.set_seq(42);
  p.set_t_ns(1'234'567'890'123LL);
  p.set_frame_index(37037);
  p.set_frame_t_ns(1'234'566'666'666LL);
  p.set_publish_t_ns(1'234'570'000'000LL);
  p.set_num_joints(24);
  for (int j = 0; j < 24; ++j) {
    p.add_local_quat_wxyz(1.0f);
    p.add_local_quat_wxyz(0.01f * j);
    p.add_local_quat_wxyz(-0.02f * j);
    p.add_local_quat_wxyz(0.5f);
  }
  p.mutable_root_translation_m()->set_x(0.1f);
  p.mutable_root_translation_m()->set_y(0.92f);
  p.mutable_root_translation_m()->set_z(-0.3f);
  for (int i = 0; i < 22 * 3; ++i) p.add_joint_positions_m(0.001f * i);
  p.set_active_sensors(0b10111);
  p.set_active_modalities(v1::MODALITY_IMU | v1::MODALITY_TEXT);
  p.set_confidence(0.75f);

  const std::string bytes = p.SerializeAsString();
  v1::Pose q;
  REQUIRE(q.ParseFromString(bytes));
  CHECK(q.seq() == 42);
  CHECK(q.t_ns() == 1'234'567'890'123LL);
  CHECK(q.frame_index() == 37037);
  CHECK(q.num_joints() == 24);
  REQUIRE(q.local_quat_wxyz_size() == 96);
  CHECK(q.local_quat_wxyz(4 * 23 + 1) == 0.01f * 23);
  CHECK(q.root_translation_m().y() == 0.92f);
  REQUIRE(q.joint_positions_m_size() == 66);
  CHECK(q.joint_positions_m(65) == 0.001f * 65);
  CHECK(q.active_sensors() == 0b10111u);
  CHECK(q.active_modalities() == 3u);
  CHECK(q.confidence() == 0.75f);
  // Packed floats: a 24-joint pose stays small enough for one datagram-sized ZeroMQ frame.
  CHECK(bytes.size() < 800);
}

TEST_CASE("imu frames, status and events survive serialization", "[proto]") {
  v1::ImuFrame f;
  f.set_seq(7);
  f.set_frame_index(3);
  f.set_present_sensors(0b00011);
  auto* r = f.add_readings();
  r->set_location(v1::IMU_LOCATION_LW);
  r->set_sensor_id(12);
  r->set_present(true);
  r->mutable_q_world_bone()->set_w(1.0f);
  r->mutable_acc_world_mps2()->set_z(-2.5f);
  r->set_raw_acc_includes_gravity(true);
  v1::ImuFrame f2;
  REQUIRE(f2.ParseFromString(f.SerializeAsString()));
  REQUIRE(f2.readings_size() == 1);
  CHECK(f2.readings(0).location() == v1::IMU_LOCATION_LW);
  CHECK(f2.readings(0).acc_world_mps2().z() == -2.5f);

  v1::Status s;
  s.set_protocol_version(proto::kProtocolVersion);
  s.set_uptime_s(12.5);
  auto* ss = s.add_sensors();
  ss->set_location(v1::IMU_LOCATION_RP);
  ss->set_rate_hz(99.5f);
  ss->set_ring_drops(3);
  s.mutable_latency()->set_p99_ms(18.0f);
  s.mutable_recording()->set_active(true);
  s.mutable_recording()->set_path("/tmp/a.e4rec");
  auto* e = s.add_errors();
  e->set_kind("parse_error");
  e->set_count(2);
  s.set_calibration(v1::CALIBRATION_STATE_CALIBRATED);
  v1::Status s2;
  REQUIRE(s2.ParseFromString(s.SerializeAsString()));
  CHECK(s2.protocol_version() == 1u);
  CHECK(s2.sensors(0).ring_drops() == 3u);
  CHECK(s2.latency().p99_ms() == 18.0f);
  CHECK(s2.recording().path() == "/tmp/a.e4rec");
  CHECK(s2.errors(0).kind() == "parse_error");
  CHECK(s2.calibration() == v1::CALIBRATION_STATE_CALIBRATED);

  v1::Event ev;
  ev.set_kind(v1::EVENT_KIND_SENSOR_LOST);
  ev.set_location(v1::IMU_LOCATION_H);
  ev.set_message("no data for 0.5 s");
  v1::Event ev2;
  REQUIRE(ev2.ParseFromString(ev.SerializeAsString()));
  CHECK(ev2.kind() == v1::EVENT_KIND_SENSOR_LOST);
  CHECK(ev2.message() == "no data for 0.5 s");
}

TEST_CASE("control requests carry exactly one command; replies carry the status", "[proto]") {
  std::vector<v1::Request> reqs(7);
  reqs[0].mutable_status();
  reqs[1].mutable_calibrate();
  reqs[2].mutable_start_recording()->set_path("take1.e4rec");
  reqs[3].mutable_stop_recording();
  reqs[4].mutable_set_description()->set_text("a person walks in a circle");
  reqs[5].mutable_set_active_sensors()->set_mask(0b00111);
  reqs[6].mutable_shutdown();
  const v1::Request::CommandCase want[] = {v1::Request::kStatus,         v1::Request::kCalibrate,
                                           v1::Request::kStartRecording, v1::Request::kStopRecording,
                                           v1::Request::kSetDescription, v1::Request::kSetActiveSensors,
                                           v1::Request::kShutdown};
  for (size_t i = 0; i < reqs.size(); ++i) {
    reqs[i].set_id(100 + i);
    reqs[i].set_protocol_version(proto::kProtocolVersion);
    v1::Request back;
    REQUIRE(back.ParseFromString(reqs[i].SerializeAsString()));
    CHECK(back.command_case() == want[i]);
    CHECK(back.id() == 100 + i);
  }
  // Setting a second command replaces the first (oneof).
  v1::Request r;
  r.mutable_calibrate();
  r.mutable_set_description()->set_text("x");
  CHECK(r.command_case() == v1::Request::kSetDescription);
  CHECK_FALSE(r.has_calibrate());
  // An empty request has no command: the daemon answers ok = false.
  CHECK(v1::Request().command_case() == v1::Request::COMMAND_NOT_SET);

  v1::Reply rep;
  rep.set_id(105);
  rep.set_ok(false);
  rep.set_error("unknown sensor mask bit 7");
  rep.mutable_status()->set_enabled_sensors(0b00111);
  v1::Reply rep2;
  REQUIRE(rep2.ParseFromString(rep.SerializeAsString()));
  CHECK_FALSE(rep2.ok());
  CHECK(rep2.error() == "unknown sensor mask bit 7");
  CHECK(rep2.status().enabled_sensors() == 0b00111u);
}

TEST_CASE("readers skip fields they do not know; garbage does not parse", "[proto]") {
  // A newer writer's Pose with an extra field 99 (varint 5) parses, known fields intact.
  v1::Pose p;
  p.set_seq(9);
  std::string bytes = p.SerializeAsString();
  bytes += std::string("\x98\x06\x05", 3);  // key (99 << 3 | 0) = 792 = 0x98 0x06, value 5
  v1::Pose q;
  REQUIRE(q.ParseFromString(bytes));
  CHECK(q.seq() == 9);
  // Truncated or random bytes are rejected, never a crash.
  v1::Status s;
  s.mutable_recording()->set_path("some/long/path/name.e4rec");
  const std::string good = s.SerializeAsString();
  v1::Status t;
  CHECK_FALSE(t.ParseFromString(good.substr(0, good.size() - 3)));
  CHECK_FALSE(t.ParseFromString(std::string("\xff\xff\xff\xff\xff\xff\xff\xff\xff\xff\xff", 11)));
  // Wire bytes of a small pose are fixed: seq = field 1 varint, t_ns = field 2 varint.
  v1::Pose tiny;
  tiny.set_seq(1);
  tiny.set_t_ns(2);
  CHECK(tiny.SerializeAsString() == std::string("\x08\x01\x10\x02", 4));
}

TEST_CASE("topics are fixed and none is a prefix of another", "[proto]") {
  const std::string_view topics[] = {proto::kTopicPose, proto::kTopicImu, proto::kTopicStatus, proto::kTopicEvent};
  CHECK(topics[0] == "pose");
  CHECK(topics[1] == "imu");
  CHECK(topics[2] == "status");
  CHECK(topics[3] == "event");
  for (auto a : topics) {
    for (auto b : topics) {
      if (a != b) CHECK(b.substr(0, a.size()) != a);  // ZeroMQ subscriptions match by prefix
    }
  }
}

// Field numbers and enum values are part of the wire contract (docs/PROTOCOL.md "Versioning"): this
// table may only grow. Renumbering, reusing or removing an entry must fail here.
TEST_CASE("field numbers and enum values of ego4o.v1 are frozen", "[proto]") {
  const std::map<std::string, int> frozen = {
      {"Vec3.x", 1},
      {"Vec3.y", 2},
      {"Vec3.z", 3},
      {"Quaternion.w", 1},
      {"Quaternion.x", 2},
      {"Quaternion.y", 3},
      {"Quaternion.z", 4},
      {"Pose.seq", 1},
      {"Pose.t_ns", 2},
      {"Pose.frame_index", 3},
      {"Pose.frame_t_ns", 4},
      {"Pose.publish_t_ns", 5},
      {"Pose.num_joints", 6},
      {"Pose.local_quat_wxyz", 7},
      {"Pose.root_translation_m", 8},
      {"Pose.joint_positions_m", 9},
      {"Pose.active_sensors", 10},
      {"Pose.active_modalities", 11},
      {"Pose.confidence", 12},
      {"ImuReading.location", 1},
      {"ImuReading.sensor_id", 2},
      {"ImuReading.present", 3},
      {"ImuReading.acc_world_mps2", 4},
      {"ImuReading.q_world_bone", 5},
      {"ImuReading.raw_acc_mps2", 6},
      {"ImuReading.raw_acc_includes_gravity", 7},
      {"ImuReading.raw_q_world_sensor", 8},
      {"ImuFrame.seq", 1},
      {"ImuFrame.t_ns", 2},
      {"ImuFrame.frame_index", 3},
      {"ImuFrame.frame_t_ns", 4},
      {"ImuFrame.present_sensors", 5},
      {"ImuFrame.readings", 6},
      {"SensorStatus.location", 1},
      {"SensorStatus.sensor_id", 2},
      {"SensorStatus.driver", 3},
      {"SensorStatus.present", 4},
      {"SensorStatus.calibrated", 5},
      {"SensorStatus.rate_hz", 6},
      {"SensorStatus.samples", 7},
      {"SensorStatus.ring_drops", 8},
      {"SensorStatus.seq_gaps", 9},
      {"SensorStatus.late", 10},
      {"SensorStatus.last_sample_age_ms", 11},
      {"SensorStatus.seq_reordered", 12},
      {"SensorStatus.seq_duplicates", 13},
      {"LatencyStats.p50_ms", 1},
      {"LatencyStats.p90_ms", 2},
      {"LatencyStats.p99_ms", 3},
      {"LatencyStats.max_ms", 4},
      {"LatencyStats.count", 5},
      {"RecordingState.active", 1},
      {"RecordingState.path", 2},
      {"RecordingState.bytes", 3},
      {"RecordingState.records", 4},
      {"RecordingState.started_t_ns", 5},
      {"ErrorCount.kind", 1},
      {"ErrorCount.count", 2},
      {"Status.seq", 1},
      {"Status.t_ns", 2},
      {"Status.protocol_version", 3},
      {"Status.daemon_version", 4},
      {"Status.uptime_s", 5},
      {"Status.frame_rate_hz", 6},
      {"Status.sensors", 7},
      {"Status.active_sensors", 8},
      {"Status.enabled_sensors", 9},
      {"Status.latency", 10},
      {"Status.model_latency", 11},
      {"Status.recording", 12},
      {"Status.errors", 13},
      {"Status.calibration", 14},
      {"Status.calibration_progress", 15},
      {"Status.description", 16},
      {"Status.poses_published", 17},
      {"Status.publish_drops", 18},
      {"Event.seq", 1},
      {"Event.t_ns", 2},
      {"Event.kind", 3},
      {"Event.message", 4},
      {"Event.location", 5},
      {"StartRecordingRequest.path", 1},
      {"SetDescriptionRequest.text", 1},
      {"SetActiveSensorsRequest.mask", 1},
      {"Request.id", 1},
      {"Request.protocol_version", 2},
      {"Request.status", 10},
      {"Request.calibrate", 11},
      {"Request.start_recording", 12},
      {"Request.stop_recording", 13},
      {"Request.set_description", 14},
      {"Request.set_active_sensors", 15},
      {"Request.shutdown", 16},
      {"Reply.id", 1},
      {"Reply.ok", 2},
      {"Reply.error", 3},
      {"Reply.status", 4},
      {"Reply.protocol_version", 5},
      {"IMU_LOCATION_UNSPECIFIED", 0},
      {"IMU_LOCATION_H", 1},
      {"IMU_LOCATION_LW", 2},
      {"IMU_LOCATION_RW", 3},
      {"IMU_LOCATION_LP", 4},
      {"IMU_LOCATION_RP", 5},
      {"MODALITY_NONE", 0},
      {"MODALITY_IMU", 1},
      {"MODALITY_TEXT", 2},
      {"MODALITY_IMAGE", 4},
      {"CALIBRATION_STATE_UNSPECIFIED", 0},
      {"CALIBRATION_STATE_UNCALIBRATED", 1},
      {"CALIBRATION_STATE_WAITING_FOR_STILLNESS", 2},
      {"CALIBRATION_STATE_CALIBRATED", 3},
      {"EVENT_KIND_UNSPECIFIED", 0},
      {"EVENT_KIND_SENSOR_CONNECTED", 1},
      {"EVENT_KIND_SENSOR_LOST", 2},
      {"EVENT_KIND_CALIBRATION_STARTED", 3},
      {"EVENT_KIND_CALIBRATION_DONE", 4},
      {"EVENT_KIND_CALIBRATION_FAILED", 5},
      {"EVENT_KIND_RECORDING_STARTED", 6},
      {"EVENT_KIND_RECORDING_STOPPED", 7},
      {"EVENT_KIND_DESCRIPTION_CHANGED", 8},
      {"EVENT_KIND_ACTIVE_SENSORS_CHANGED", 9},
      {"EVENT_KIND_ERROR", 10},
      {"EVENT_KIND_SHUTDOWN", 11},
  };
  const auto* file = v1::Pose::descriptor()->file();
  CHECK(file->package() == "ego4o.v1");
  std::map<std::string, int> now;
  for (int i = 0; i < file->message_type_count(); ++i) {
    const auto* m = file->message_type(i);
    for (int j = 0; j < m->field_count(); ++j) now[m->name() + "." + m->field(j)->name()] = m->field(j)->number();
  }
  for (int i = 0; i < file->enum_type_count(); ++i) {
    const auto* e = file->enum_type(i);
    for (int j = 0; j < e->value_count(); ++j) now[e->value(j)->name()] = e->value(j)->number();
  }
  for (const auto& [name, number] : frozen) {
    INFO(name);
    REQUIRE(now.count(name) == 1);
    CHECK(now.at(name) == number);
  }
  CHECK(now.size() >= frozen.size());
}
