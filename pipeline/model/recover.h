// HumanML3D features -> joint positions in libtorch (differentiable), and the root-relative MPJPE.
#pragma once

#include <ATen/core/Tensor.h>

namespace ego4o::model {

// recover_from_ric (humanml3d.md §6) on de-normalised features [B, T, 263] (or [T, 263]) -> global
// joints [B, T, 22, 3] (or [T, 22, 3]) in metres: the root path integrated from the yaw and velocity
// channels, the ric positions rotated back out of the heading frame. Autograd flows through it.
at::Tensor recover_from_ric(const at::Tensor& features);

// Root yaw quaternions (w, x, y, z) [.., T, 4] and root positions [.., T, 3] (recover_root_rot_pos).
void recover_root_rot_pos(const at::Tensor& features, at::Tensor& r_rot_quat, at::Tensor& r_pos);

// Active rotation of v [.., 3] by unit quaternions q [.., 4] (w first; humanml3d.md §7).
at::Tensor qrot(const at::Tensor& q, const at::Tensor& v);

// Per-frame root-relative MPJPE (conventions.md "Metrics"): joint 0 subtracted from both, mean L2 over the
// 22 joints. [.., T, 22, 3] x2 -> [.., T] metres.
at::Tensor mpjpe_per_frame_m(const at::Tensor& pred_joints, const at::Tensor& gt_joints);

// Joints minus joint 0 per frame.
at::Tensor root_relative(const at::Tensor& joints);

// The joint-position training term of the VQ-VAE, the encoder and the baseline: MSE (m²) of root-relative
// joints, predicted vs ground truth.
at::Tensor root_relative_joint_mse(const at::Tensor& pred_joints, const at::Tensor& gt_joints);

}  // namespace ego4o::model
