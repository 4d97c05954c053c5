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
  // Not in Eq. 2: a weight on the facing term (EnergyTerms::facing). 0 is the seed's energy.
  double lambda_facing = 0.0;
  // Not in Eq. 2: a weight on the roughness of the change the refinement makes (smoothness(), below). Eq. 2
  // alone fits each frame's sensor noise (docs/RESULTS.md, "Runtime refinement"); this lets the optimiser
  // turn and bend the decoded motion slowly but not add jitter to it. 0 is the seed's energy.
  double lambda_smooth = 0.0;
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
// `facing` [B] is not in Eq. 2. It is the heading that the limb term cannot see: a thigh sensor's direction
// along the femur says nothing of the body's facing when the leg hangs straight, and the head sensor has no
// decoded bone at all. It compares, in the horizontal plane, a line across the decoded body with the same line
// of the sensor's frame: LP and RP, the line from the right to the left hip joint (2 -> 1) against R times that
// line in the rest pose (the femur swings about it, so it follows the pelvis); H, the line between the
// shoulders (17 -> 16) against R times the rest shoulder line, but only in frames where neither thigh sensor is
// worn (active, whether or not its sample dropped out): the head turns against the body twice as far as a thigh does
// (below), and fitting both lines at once distorted the decoded pose (PA-MPJPE 12 mm worse with LP+H; docs/RESULTS.md,
// "Facing and smoothness terms"). Each frame costs the squared distance of the two horizontal unit vectors (2 - 2 cos
// of the yaw between them), weighted by the measured line's horizontal length, so a sensor whose line stands near
// vertical (lying on one side) counts little. Where the decoded line stands within 5.7 degrees of vertical, its
// horizontal part is divided by a tenth of its 3-D length instead of its own length, so the pull stays bounded where
// the decoded body lies on its side (its yaw is ill-defined there, and the limb term must stand it up first). On the
// evaluation split's ground truth the lines agree to 9 degrees (thighs; a hip rotates in and out) and 17 (the head
// turns against the shoulders) on average (numpy, session 15).
struct EnergyTerms {
  at::Tensor acc;     // L_a [B]
  at::Tensor ori;     // L_r [B]
  at::Tensor facing;  // [B], not in Eq. 2 (above)
};
EnergyTerms energy_terms(const at::Tensor& joints, const at::Tensor& imu, const at::Tensor& active, double fps);
// lambda_acc * acc + lambda_ori * ori + lambda_facing * facing, [B].
at::Tensor energy(const at::Tensor& joints, const at::Tensor& imu, const at::Tensor& active, double fps,
                  const RefineConfig& cfg);

// The roughness [B] of the change from start joints [B, T, 22, 3] to joints: the second difference over adjacent
// frames of (joints - start), times fps^2 and divided by 30 (the acceleration term's units), squared, mean over
// the 22 joints and the inner frames. A change that is constant or linear in time costs nothing and a slow one
// little, while frame-to-frame wobble costs the most. Differentiable in joints.
at::Tensor smoothness(const at::Tensor& joints, const at::Tensor& start, double fps);

// Latents [B, C, T'] -> decoded joints [B, T, 22, 3], differentiable (the frozen decoder, the features'
// de-normalisation and recover_from_ric).
using JointDecoder = std::function<at::Tensor(const at::Tensor& latents)>;

struct RefineStats {
  int64_t windows = 0;
  int64_t evaluations = 0;   // energy + gradient evaluations (the line search's included)
  double energy_before = 0;  // the minimised energy (smoothness term included), summed over the windows
  double energy_after = 0;
  double seconds = 0;
  void add(const RefineStats& o);
  nlohmann::json to_json() const;  // means per window
};

// One L-BFGS run on the sum of the windows' energies (energy(), plus lambda_smooth x smoothness() against the
// decoding of latents0 when lambda_smooth > 0), from latents0 [B, C, T'], which is not modified. The code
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
