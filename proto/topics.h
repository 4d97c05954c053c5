// Wire constants shared by the publisher and clients: protocol version and PUB topics (docs/PROTOCOL.md).
#pragma once

#include <cstdint>
#include <string_view>

namespace ego4o::proto {

// Bumped only with a new protobuf package (ego4o.v2 ...); additive changes keep it.
constexpr uint32_t kProtocolVersion = 1;

// First frame of every PUB message; the second frame is the serialized message of that topic.
// Subscribers filter by prefix, so no topic is a prefix of another.
constexpr std::string_view kTopicPose = "pose";      // ego4o.v1.Pose
constexpr std::string_view kTopicImu = "imu";        // ego4o.v1.ImuFrame
constexpr std::string_view kTopicStatus = "status";  // ego4o.v1.Status
constexpr std::string_view kTopicEvent = "event";    // ego4o.v1.Event

}  // namespace ego4o::proto
