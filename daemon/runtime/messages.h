// Wire messages from pipeline values (Pose, ImuFrame, Event), a reflection-based JSON form, and one-line summaries for
// `ego4o tap`.
#pragma once

#include <nlohmann/json.hpp>

#include <optional>
#include <string>

#include "pipeline/stream/calibration.h"
#include "pipeline/stream/estimator.h"
#include "pipeline/stream/resampler.h"
#include "proto/ego4o.pb.h"

namespace ego4o::runtime {

// seq and publish_t_ns are left to the publisher. num_joints 22, or 24 with the hands' local
// rotations copied from the wrists' (SMPL 22 <- 20, 23 <- 21).
v1::Pose to_pose_message(const stream::PoseFrame& f, int num_joints, bool text_used = false);

// The model input of one frame: calibrated values and the raw resampled ones (docs/PROTOCOL.md "imu").
v1::ImuFrame to_imu_message(const stream::ResampledFrame& raw, const stream::CalibratedFrame& cal);

v1::Event make_event(v1::EventKind kind, int64_t t_ns, std::string message,
                     std::optional<core::ImuLocation> location = std::nullopt);

v1::ImuLocation to_wire(core::ImuLocation l);

// Any message as JSON with proto field names; 64-bit integers stay JSON numbers (unlike protobuf's
// canonical JSON, which writes them as strings), enums as their names, and repeated fields as arrays.
nlohmann::json message_to_json(const google::protobuf::Message& m);

// Human-readable one-liners (multi-line for status) for `ego4o tap` without --json.
std::string pose_summary(const v1::Pose& p);
std::string status_summary(const v1::Status& s);
std::string event_summary(const v1::Event& e);
std::string imu_summary(const v1::ImuFrame& f);

}  // namespace ego4o::runtime
