// Runtime refinement (seed 6.2.3, Eq. 2): the frozen decoder's latent is optimised with L-BFGS so that
// the decoded motion agrees with what the IMUs measured (libtorch).
#pragma once

#include <ATen/core/Tensor.h>

#include <cstdint>
#include <functional>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

namespace torch::nn {
class Module;
}

namespace ego4o::refine {

// Eq. 2: E = lambda_acc * L_a + lambda_ori * L_r, per window, each term a mean over frames and a sum over
// the present sensors (ego4o-code.md §4):
//   L_r  the four limb sensors (LW, RW, LP, RP). The unit vector of the sensor's bone in the decoded joints
//        (forearm 18 -> 20, 19 -> 21, thigh 1 -> 4, 2 -> 5) against the measured R_world_sensor applied to
//        the SMPL rest direction of that bone (a synthetic sensor frame is the bone frame, imu-synthesis.md
//        §1). The head is a leaf of SMPL-22: no decoded bone shows its orientation, so it has no L_r term,
//        as in the code release.
//   L_a  all five sensors. The site's acceleration in the decoded joints (imu::sensor_sites, its fixed
//        offset turned by the measured orientation), by the synthetic IMUs' stencil
//        (imu::stencil_frames: a 1/15 s span), against the measured acceleration; both divided by 30, the
//        scale the models see (conventions.md "IMUs"), over the frames where the full stencil fits.
// Squared L2 as in the paper (the code release: SmoothL1 on the orientation term only). Where this differs from
// both (ego4o-code.md §4): the target of a limb bone is R times its SMPL rest direction (the release compares
// fixed axes, R e_x, -R e_x, -R e_y; the paper M R [0, 1, 0]); terms are means over frames (the paper: sums), so
// the weights do not depend on the window length; a sample counts when its rotation is not all zero (the
// release: det R > 0.1).
// Known bias: the dataset's joints, and so the decoded ones, are on HumanML3D's uniform skeleton, whose root
// path is scaled by target / subject leg length, while the measured accelerations come from the subject's own
// body. On the evaluation split's ground truth with clean IMUs L_r is about 0 but L_a is not: the best scale of
// the decoded accelerations is 0.83 (head) to 0.97 (pockets) on average over windows, sd 0.16 (a read-only
// review's numpy, session 13). Small at lambda_acc 0.01.
struct RefineConfig {
  double lambda_acc = 0.01;  // the seed's lambda_a (accelerations are noisy, hence the small weight)
  double lambda_ori = 1.0;   // the seed's lambda_r
  // torch::optim::LBFGS with the seed's settings: lr 1, tolerance 1e-6, history 200, strong Wolfe line
  // search. Iterations: the code release's 50 (it uses lr 0.5, history 20). The paper's offline bound is 1000,
  // which on our data fits the IMU noise and loses most of the gain (docs/RESULTS.md, "Runtime refinement").
  // As in PyTorch, energy evaluations are capped at 1.25 x max_iters, and that cap is usually what stops a run.
  int max_iters = 50;
  double lr = 1.0;
  double tolerance_change = 1e-6;
  int history = 200;
  bool strong_wolfe = true;
  void validate() const;  // throws std::invalid_argument naming the field
  nlohmann::json to_json() const;
};

// Per-window terms [B] (not yet weighted) of the decoded joints [B, T, 22, 3] (metres, the dataset's
// aligned world frame) against raw IMUs [B, T, 5, 12] (dataset layout: acc_world_mps2 3, R_world_sensor
// row-major 9) under the active sensors, [B, 5] or [B, T, 5] 0/1; a dropped sample (all-zero rotation) of an
// active sensor is left out. Differentiable in the joints.
struct EnergyTerms {
  at::Tensor acc;  // L_a [B]
  at::Tensor ori;  // L_r [B]
};
EnergyTerms energy_terms(const at::Tensor& joints, const at::Tensor& imu, const at::Tensor& active, double fps);
// lambda_acc * acc + lambda_ori * ori, [B].
at::Tensor energy(const at::Tensor& joints, const at::Tensor& imu, const at::Tensor& active, double fps,
                  const RefineConfig& cfg);

// Latents [B, C, T'] -> decoded joints [B, T, 22, 3], differentiable (the frozen decoder, the features'
// de-normalisation and recover_from_ric).
using JointDecoder = std::function<at::Tensor(const at::Tensor& latents)>;

struct RefineStats {
  int64_t windows = 0;
  int64_t evaluations = 0;   // energy + gradient evaluations (the line search's included)
  double energy_before = 0;  // summed over the windows
  double energy_after = 0;
  double seconds = 0;
  void add(const RefineStats& o);
  nlohmann::json to_json() const;  // means per window
};

// One L-BFGS run on the sum of the windows' energies, from latents0 [B, C, T'], which is not modified. The code
// release batches windows the same way. Their energies are independent, but the run shares its step lengths,
// curvature history and stopping tests (tolerance_change is absolute, on the sum). So a window's result depends
// a little on the batch it is in: eval capture's --batch is part of a result's recipe. Returns the refined
// latents (no gradient); they are never re-quantised. Gradients are enabled inside whatever the caller's
// mode. `stats` (optional) gets the evaluations and the energy before and after.
at::Tensor refine_latents(const JointDecoder& decode, const at::Tensor& latents0, const at::Tensor& imu,
                          const at::Tensor& active, double fps, const RefineConfig& cfg, RefineStats* stats = nullptr);

// Turns off requires_grad on a module's parameters for its lifetime (the frozen decoder: its weight
// gradients would only cost time), restoring each one's flag afterwards.
class FrozenParameters {
 public:
  explicit FrozenParameters(torch::nn::Module& module);
  ~FrozenParameters();
  FrozenParameters(const FrozenParameters&) = delete;
  FrozenParameters& operator=(const FrozenParameters&) = delete;

 private:
  std::vector<at::Tensor> params_;
  std::vector<bool> flags_;
};

}  // namespace ego4o::refine
