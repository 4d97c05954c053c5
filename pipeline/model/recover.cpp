// recover_from_ric in libtorch, written from humanml3d.md §6-7 (the T2M-GPT/MoMask recovery).
#include "pipeline/model/recover.h"

#include <ATen/ATen.h>

namespace ego4o::model {

at::Tensor qrot(const at::Tensor& q, const at::Tensor& v) {
  const auto w = q.narrow(-1, 0, 1);
  const auto u = q.narrow(-1, 1, 3);
  const auto uv = at::linalg_cross(u, v, -1);
  const auto uuv = at::linalg_cross(u, uv, -1);
  return v + 2.0 * (w * uv + uuv);
}

namespace {
at::Tensor qinv(const at::Tensor& q) { return q * at::tensor({1.0f, -1.0f, -1.0f, -1.0f}, q.options()); }
}  // namespace

void recover_root_rot_pos(const at::Tensor& data, at::Tensor& r_rot_quat, at::Tensor& r_pos) {
  TORCH_CHECK(data.dim() >= 2 && data.size(-1) == 263, "recover: expected [.., T, 263], got ", data.sizes());
  const int64_t t = data.size(-2);
  // a[0] = 0, a[t] = sum_{k<t} f0[k]; f0 is the half yaw increment, so q = (cos a, 0, sin a, 0).
  const auto rot_vel = data.select(-1, 0);
  const auto shifted = at::cat({at::zeros_like(rot_vel.narrow(-1, 0, 1)), rot_vel.narrow(-1, 0, t - 1)}, -1);
  const auto ang = at::cumsum(shifted, -1);
  const auto zero = at::zeros_like(ang);
  r_rot_quat = at::stack({at::cos(ang), zero, at::sin(ang), zero}, -1);
  // P[0] = 0; step t >= 1 = qrot(q[t]^-1, (f1[t-1], 0, f2[t-1])); cumulative sum; y = root height f3.
  const auto vel = data.narrow(-2, 0, t - 1);
  auto steps = at::stack({vel.select(-1, 1), at::zeros_like(vel.select(-1, 1)), vel.select(-1, 2)}, -1);
  steps = at::cat({at::zeros_like(steps.narrow(-2, 0, 1)), steps}, -2);
  const auto pos = at::cumsum(qrot(qinv(r_rot_quat), steps), -2);
  r_pos = at::stack({pos.select(-1, 0), data.select(-1, 3), pos.select(-1, 2)}, -1);
}

at::Tensor recover_from_ric(const at::Tensor& features) {
  at::Tensor q, root;
  recover_root_rot_pos(features, q, root);
  auto sizes = features.sizes().vec();
  sizes.back() = 21;
  sizes.push_back(3);
  const auto ric = features.narrow(-1, 4, 63).reshape(sizes);  // [.., T, 21, 3], joints 1..21
  auto q_sizes = sizes;
  q_sizes.back() = 4;
  // J_j[t] = qrot(q[t]^-1, ric_j[t]) + (P.x[t], 0, P.z[t]); J_0 = P.
  auto joints = qrot(qinv(q).unsqueeze(-2).expand(q_sizes), ric);
  const auto xz = at::stack({root.select(-1, 0), at::zeros_like(root.select(-1, 0)), root.select(-1, 2)}, -1);
  joints = joints + xz.unsqueeze(-2);
  return at::cat({root.unsqueeze(-2), joints}, -2);
}

at::Tensor root_relative(const at::Tensor& joints) { return joints - joints.narrow(-2, 0, 1); }

at::Tensor root_relative_joint_mse(const at::Tensor& pred_joints, const at::Tensor& gt_joints) {
  return at::mse_loss(root_relative(pred_joints), root_relative(gt_joints));
}

at::Tensor mpjpe_per_frame_m(const at::Tensor& pred, const at::Tensor& gt) {
  TORCH_CHECK(pred.sizes() == gt.sizes() && pred.dim() >= 2 && pred.size(-1) == 3, "mpjpe: shapes ", pred.sizes(),
              " and ", gt.sizes());
  return (root_relative(pred) - root_relative(gt)).norm(2, -1).mean(-1);
}

}  // namespace ego4o::model
