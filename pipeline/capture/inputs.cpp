// Token and baseline-input builders (conventions.md "Tokens", "Missing sensors"; imu-synthesis.md §3).
#include "pipeline/capture/inputs.h"

#include <torch/torch.h>

#include <array>
#include <initializer_list>
#include <sstream>
#include <stdexcept>

#include "pipeline/core/skeleton.h"
#include "pipeline/features/humanml3d.h"

namespace ego4o::capture {

namespace {

void check_imu(const at::Tensor& imu, const char* who) {
  if (!imu.defined() || imu.dim() != 4 || imu.size(2) != core::kNumImuLocations || imu.size(3) != kImuValues) {
    std::ostringstream s;
    s << who << ": imu must be [B, T, 5, 12], got " << (imu.defined() ? imu.sizes() : at::IntArrayRef{});
    throw std::invalid_argument(s.str());
  }
}

// [B, 5] or [B, T, 5] -> [B, T, 5, 1] float, broadcastable over the raw values.
at::Tensor expand_active(const at::Tensor& active, const at::Tensor& imu, const char* who) {
  const int64_t b = imu.size(0), t = imu.size(1);
  at::Tensor a = active.to(imu.options().dtype(torch::kFloat));
  if (a.dim() == 2 && a.size(0) == b && a.size(1) == core::kNumImuLocations) {
    a = a.unsqueeze(1).expand({b, t, core::kNumImuLocations});
  } else if (!(a.dim() == 3 && a.size(0) == b && a.size(1) == t && a.size(2) == core::kNumImuLocations)) {
    std::ostringstream s;
    s << who << ": active must be [B, 5] or [B, T, 5] for imu " << imu.sizes() << ", got " << active.sizes();
    throw std::invalid_argument(s.str());
  }
  // Anything nonzero counts as present; the product below must be an exact 0 or 1.
  return (a != 0).to(imu.scalar_type()).unsqueeze(-1);
}

}  // namespace

at::Tensor mask_tensor(const std::vector<core::ImuMask>& masks) {
  auto out = torch::zeros({static_cast<int64_t>(masks.size()), core::kNumImuLocations}, torch::kFloat);
  auto acc = out.accessor<float, 2>();
  for (size_t b = 0; b < masks.size(); ++b) {
    for (int l = 0; l < core::kNumImuLocations; ++l) acc[b][l] = (masks[b] >> l) & 1u ? 1.f : 0.f;
  }
  return out;
}

at::Tensor build_imu_tokens(const at::Tensor& imu, const at::Tensor& active) {
  check_imu(imu, "build_imu_tokens");
  const int64_t b = imu.size(0), t = imu.size(1);
  if (t % kFramesPerToken != 0 || t == 0) {
    throw std::invalid_argument("build_imu_tokens: frames (" + std::to_string(t) +
                                ") must be a positive multiple of 4");
  }
  const auto a = expand_active(active, imu, "build_imu_tokens");
  // Multiplying by 0 would keep NaN/inf of an absent sensor's garbage; select instead.
  const auto raw = torch::where(a > 0, imu, torch::zeros({}, imu.options()));
  const auto acc = raw.narrow(-1, 0, 3) / kModelAccScale;
  const auto rows = raw.narrow(-1, 3, 6);        // row-major R: its first 6 values are the first two rows
  auto per_frame = torch::cat({acc, rows}, -1);  // [B, T, 5, 9]
  per_frame = torch::cat({torch::zeros({b, t, 1, kValuesPerFrame}, per_frame.options()), per_frame}, 2);  // + root
  // [B, T/4, 4, 6, 9] -> [B, T/4, 6, 4, 9] -> frame-major 36 per slot.
  return per_frame.reshape({b, t / kFramesPerToken, kFramesPerToken, core::kNumSlots, kValuesPerFrame})
      .permute({0, 1, 3, 2, 4})
      .reshape({b, t / kFramesPerToken, core::kNumSlots, kTokenValues})
      .contiguous();
}

at::Tensor build_imu_tokens(const at::Tensor& imu, const std::vector<core::ImuMask>& masks) {
  return build_imu_tokens(imu, mask_tensor(masks).to(imu.device()));
}

at::Tensor build_baseline_inputs(const at::Tensor& imu, const at::Tensor& active) {
  check_imu(imu, "build_baseline_inputs");
  const int64_t b = imu.size(0), t = imu.size(1);
  const auto a = expand_active(active, imu, "build_baseline_inputs");
  const auto raw = torch::where(a > 0, imu, torch::zeros({}, imu.options()));
  const auto acc = (raw.narrow(-1, 0, 3) / kModelAccScale).reshape({b, t, 3 * core::kNumImuLocations});
  const auto rot = raw.narrow(-1, 3, 9).reshape({b, t, 9 * core::kNumImuLocations});
  return torch::cat({acc, rot}, -1).contiguous();
}

namespace {

// Location order H, LW, RW, LP, RP (imu_location.h): each location's mirror partner.
constexpr std::array<int64_t, core::kNumImuLocations> kLocationMirror = {0, 2, 1, 4, 3};

at::Tensor index_tensor(const int64_t* begin, size_t n, const at::Tensor& like) {
  return torch::from_blob(const_cast<int64_t*>(begin), {static_cast<int64_t>(n)}, torch::kLong)
      .clone()
      .to(like.device());
}

// The mirror functions take any leading dimensions; `trailing` are the last ones they need.
void check_trailing(const at::Tensor& t, std::initializer_list<int64_t> trailing, const char* who, const char* name,
                    const char* shape) {
  bool ok = t.defined() && t.dim() >= static_cast<int64_t>(trailing.size());
  for (size_t i = 0; ok && i < trailing.size(); ++i)
    ok = t.size(t.dim() - static_cast<int64_t>(trailing.size()) + static_cast<int64_t>(i)) == trailing.begin()[i];
  if (!ok) {
    std::ostringstream s;
    s << who << ": " << name << " must be " << shape << ", got " << (t.defined() ? t.sizes() : at::IntArrayRef{});
    throw std::invalid_argument(s.str());
  }
}

void check_joints(const at::Tensor& joints, const char* who) {
  check_trailing(joints, {core::kBodyJoints, 3}, who, "joints", "[.., 22, 3]");
}

}  // namespace

at::Tensor mirror_imu(const at::Tensor& imu) {
  check_trailing(imu, {core::kNumImuLocations, kImuValues}, "mirror_imu", "imu", "[.., 5, 12]");
  // acc_x flips; (M R M)_ij = m_i m_j R_ij with m = (-1, 1, 1), row-major after the acceleration.
  static const std::array<float, kImuValues> kSign = {-1, 1, 1, 1, -1, -1, -1, 1, 1, -1, 1, 1};
  const auto sign = torch::from_blob(const_cast<float*>(kSign.data()), {kImuValues}, torch::kFloat).to(imu.options());
  const auto partners = index_tensor(kLocationMirror.data(), kLocationMirror.size(), imu);
  return (imu.index_select(-2, partners) * sign).contiguous();
}

at::Tensor mirror_active(const at::Tensor& active) {
  check_trailing(active, {core::kNumImuLocations}, "mirror_active", "active", "[.., 5]");
  return active.index_select(-1, index_tensor(kLocationMirror.data(), kLocationMirror.size(), active)).contiguous();
}

at::Tensor mirror_joint_positions(const at::Tensor& joints) {
  check_joints(joints, "mirror_joint_positions");
  std::array<int64_t, core::kBodyJoints> partner{};
  for (int j = 0; j < core::kBodyJoints; ++j) partner[static_cast<size_t>(j)] = core::kSmplMirror[j];
  const auto sign = torch::tensor({-1.0f, 1.0f, 1.0f}).to(joints.options());
  return (joints.index_select(-2, index_tensor(partner.data(), partner.size(), joints)) * sign).contiguous();
}

at::Tensor restore_mirrored_bone_lengths(const at::Tensor& joints) {
  check_joints(joints, "restore_mirrored_bone_lengths");
  const auto& target = features::target_offsets_m();
  std::vector<at::Tensor> out(core::kBodyJoints);
  out[0] = joints.select(-2, 0);
  for (int j = 1; j < core::kBodyJoints; ++j) {  // SMPL order: every parent comes before its children
    const int parent = core::kSmplParents[j];
    const double ratio =
        target[static_cast<size_t>(j)].norm() / target[static_cast<size_t>(core::kSmplMirror[j])].norm();
    out[static_cast<size_t>(j)] =
        out[static_cast<size_t>(parent)] + (joints.select(-2, j) - joints.select(-2, parent)) * ratio;
  }
  return torch::stack(out, -2);
}

}  // namespace ego4o::capture
