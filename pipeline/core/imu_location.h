// The five wearable IMU locations and the six model slots (conventions.md "Body parts = IMU slots").
#pragma once

#include <array>
#include <optional>
#include <string_view>

namespace ego4o::core {

// Sensor locations, in slot order minus the root: slot = location + 1.
enum class ImuLocation : int { H = 0, LW = 1, RW = 2, LP = 3, RP = 4 };
constexpr int kNumImuLocations = 5;
constexpr int kNumSlots = 6;  // 0 root (never an IMU), 1 H, 2 LW, 3 RW, 4 LP, 5 RP

constexpr std::array<std::string_view, kNumImuLocations> kImuLocationCodes = {"H", "LW", "RW", "LP", "RP"};

// The SMPL joint whose global rotation each sensor reads: head 15, left forearm 18 (the bone
// from the left elbow), right forearm 19, left thigh 1, right thigh 2.
constexpr std::array<int, kNumImuLocations> kImuBoneJoint = {15, 18, 19, 1, 2};

constexpr int slot_of(ImuLocation l) { return static_cast<int>(l) + 1; }
constexpr int index_of(ImuLocation l) { return static_cast<int>(l); }

inline std::optional<ImuLocation> parse_imu_location(std::string_view code) {
  for (int i = 0; i < kNumImuLocations; ++i) {
    if (kImuLocationCodes[i] == code) return static_cast<ImuLocation>(i);
  }
  return std::nullopt;
}

// A set of present sensors as a 5-bit mask (bit i = location i).
using ImuMask = unsigned;
constexpr ImuMask kAllImus = 0x1f;

}  // namespace ego4o::core
