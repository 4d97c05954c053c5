// Eq. 2's energy on decoded joints and its L-BFGS minimisation over the decoder's latent.
#include "pipeline/refine/refine.h"

#include <torch/torch.h>

#include <chrono>
#include <cmath>
#include <optional>
#include <sstream>
#include <stdexcept>

#include "pipeline/core/imu_location.h"
#include "pipeline/core/skeleton.h"
#include "pipeline/core/token_layout.h"
#include "pipeline/dataset/dataset.h"
#include "pipeline/imu/sites.h"
#include "pipeline/imu/synthesize.h"

namespace ego4o::refine {

namespace {

at::Tensor vec3(const core::Vec3& v, const at::TensorOptions& o) {
  return torch::tensor({v.x(), v.y(), v.z()}, torch::TensorOptions().dtype(torch::kDouble)).to(o);
}

// The SMPL rest direction of the bone a limb sensor reads (parent-relative offset of its child joint).
core::Vec3 rest_direction(int child_joint) { return core::kSmplRestOffsets.at(child_joint).normalized(); }

// The body line a sensor's facing is compared with (refine.h, EnergyTerms::facing): from joint `from` to joint
// `to`, and that line in the rest pose, where every bone frame is the world's.
struct FacingLine {
  int from = 0, to = 0;
  core::Vec3 rest = core::Vec3::Zero();
};

std::optional<FacingLine> facing_line(core::ImuLocation loc) {
  static const auto rest = core::smpl_forward_kinematics(
      std::vector<core::Mat3>(core::kSmplJoints, core::Mat3::Identity()), core::Vec3::Zero());
  auto line = [](int from, int to) {
    return FacingLine{from, to, (rest.p_world_m[to] - rest.p_world_m[from]).normalized()};
  };
  switch (loc) {
    case core::ImuLocation::H:
      return line(17, 16);  // right to left shoulder
    case core::ImuLocation::LP:
    case core::ImuLocation::RP:
      return line(2, 1);  // right to left hip
    default:
      return std::nullopt;  // a wrist turns too freely against the body to tell its facing
  }
}

// The horizontal (x, z) part of [..., 3] (Y up).
at::Tensor horizontal(const at::Tensor& v) { return torch::stack({v.select(-1, 0), v.select(-1, 2)}, -1); }

void check_inputs(const at::Tensor& joints, const at::Tensor& imu, const at::Tensor& active) {
  std::ostringstream m;
  if (joints.dim() != 4 || joints.size(2) < core::kBodyJoints || joints.size(3) != 3) {
    m << "refine: joints must be [B, T, 22, 3], got " << joints.sizes();
  } else if (imu.dim() != 4 || imu.size(0) != joints.size(0) || imu.size(1) != joints.size(1) ||
             imu.size(2) != core::kNumImuLocations || imu.size(3) != dataset::kImuValues) {
    m << "refine: imu must be [B, T, 5, 12] matching the joints " << joints.sizes() << ", got " << imu.sizes();
  } else if (!((active.dim() == 2 && active.size(0) == joints.size(0) && active.size(1) == core::kNumImuLocations) ||
               (active.dim() == 3 && active.size(0) == joints.size(0) && active.size(1) == joints.size(1) &&
                active.size(2) == core::kNumImuLocations))) {
    m << "refine: active must be [B, 5] or [B, T, 5], got " << active.sizes();
  }
  if (!m.str().empty()) throw std::invalid_argument(m.str());
}

}  // namespace

void RefineConfig::validate() const {
  auto bad = [](const std::string& field, const std::string& why) {
    throw std::invalid_argument("refine." + field + ": " + why);
  };
  if (!(lambda_acc >= 0) || !std::isfinite(lambda_acc)) bad("lambda_acc", "must be a finite number >= 0");
  if (!(lambda_ori >= 0) || !std::isfinite(lambda_ori)) bad("lambda_ori", "must be a finite number >= 0");
  if (!(lambda_facing >= 0) || !std::isfinite(lambda_facing)) bad("lambda_facing", "must be a finite number >= 0");
  if (!(lambda_smooth >= 0) || !std::isfinite(lambda_smooth)) bad("lambda_smooth", "must be a finite number >= 0");
  if (lambda_acc == 0 && lambda_ori == 0 && lambda_facing == 0) {
    bad("lambda_acc", "lambda_acc, lambda_ori and lambda_facing are all 0 (nothing to fit)");
  }
  if (max_iters < 1) bad("max_iters", "must be >= 1");
  if (!(lr > 0) || !std::isfinite(lr)) bad("lr", "must be > 0");
  if (!(tolerance_change >= 0)) bad("tolerance_change", "must be >= 0");
  if (history < 1) bad("history", "must be >= 1");
}

nlohmann::json RefineConfig::to_json() const {
  return {{"lambda_acc", lambda_acc},
          {"lambda_ori", lambda_ori},
          {"lambda_facing", lambda_facing},
          {"lambda_smooth", lambda_smooth},
          {"max_iters", max_iters},
          {"lr", lr},
          {"tolerance_change", tolerance_change},
          {"history", history},
          {"line_search", strong_wolfe ? "strong_wolfe" : "none"}};
}

namespace {

// energy_terms(), leaving `facing` at zero unless asked: plain Eq. 2 (lambda_facing 0) need not pay for it on
// every one of the optimiser's evaluations.
EnergyTerms compute_terms(const at::Tensor& joints, const at::Tensor& imu, const at::Tensor& active, double fps,
                          bool with_facing) {
  check_inputs(joints, imu, active);
  if (!(fps > 0)) throw std::invalid_argument("refine: fps must be > 0");
  const int64_t B = joints.size(0), T = joints.size(1);
  const auto o = joints.options();
  const auto raw = imu.to(o);
  const auto acc_meas = raw.narrow(3, 0, 3);                                              // [B, T, 5, 3]
  const auto R_meas = raw.narrow(3, 3, 9).reshape({B, T, core::kNumImuLocations, 3, 3});  // row-major
  auto w = active.to(o);
  if (w.dim() == 2) w = w.unsqueeze(1).expand({B, T, core::kNumImuLocations});
  // A dropped sample inside an active sensor's window reads acc 0 and the all-zero rotation (conventions.md
  // "Missing sensors"): it measured nothing, so it pulls on nothing. Its all-zero rotation would also misplace
  // the site's offset, so no acceleration whose stencil reaches it counts either.
  const auto valid = (R_meas.abs().sum({-2, -1}) > 0).to(o);
  const auto worn = w;  // [B, T, 5], before the dropped samples are taken out
  w = w * valid;
  const auto& sites = imu::sensor_sites();

  EnergyTerms out{torch::zeros({B}, o), torch::zeros({B}, o), torch::zeros({B}, o)};
  for (int l = 0; l < core::kNumImuLocations; ++l) {
    const auto& site = sites[static_cast<size_t>(l)];
    if (site.child_joint < 0) continue;  // the head: a leaf, no bone to compare (see refine.h)
    const auto d_meas = torch::matmul(R_meas.select(2, l), vec3(rest_direction(site.child_joint), o));  // [B, T, 3]
    const auto bone = joints.select(2, site.child_joint) - joints.select(2, site.bone_joint);
    const auto d_dec = bone / bone.norm(2, -1, true).clamp_min(1e-6);
    out.ori = out.ori + ((d_dec - d_meas).pow(2).sum(-1) * w.select(2, l)).mean(1);
  }

  if (with_facing) {
    // The head's line only where no thigh sensor is worn (refine.h). Worn, not valid: a pocket sample that dropped
    // out would otherwise hand the facing to the head for a few frames, a pull towards another yaw.
    const auto no_pocket = (worn.select(2, static_cast<int>(core::ImuLocation::LP)) +
                                worn.select(2, static_cast<int>(core::ImuLocation::RP)) ==
                            0)
                               .to(o);
    for (int l = 0; l < core::kNumImuLocations; ++l) {
      const auto loc = static_cast<core::ImuLocation>(l);
      const auto line = facing_line(loc);
      if (!line) continue;
      const auto wl = loc == core::ImuLocation::H ? w.select(2, l) * no_pocket : w.select(2, l);
      const auto m = horizontal(torch::matmul(R_meas.select(2, l), vec3(line->rest, o)));  // [B, T, 2]
      const auto m_len = m.norm(2, -1);
      const auto dec3 = joints.select(2, line->to) - joints.select(2, line->from);
      const auto dec = horizontal(dec3);
      const auto m_unit = m / m_len.unsqueeze(-1).clamp_min(1e-6);
      // The decoded unit vector's gradient grows like 1 / |dec| as the decoded line stands up (the body on its
      // side): its length is floored at a tenth of the 3-D line's, which bounds the pull and leaves the cost as
      // it was, a function of the yaw alone, wherever the line is more than asin 0.1 = 5.7 degrees off vertical.
      // Inside that cone, shrinking the horizontal part can still lower the cost. A weight on |dec| instead would
      // bound the pull too, but the optimiser could then lower the cost at any tilt by tilting the line rather
      // than turning it.
      const auto d_len = torch::maximum(dec.norm(2, -1), 0.1 * dec3.norm(2, -1)).clamp_min(1e-6);
      const auto d_unit = dec / d_len.unsqueeze(-1);
      out.facing = out.facing + ((d_unit - m_unit).pow(2).sum(-1) * m_len * wl).mean(1);
    }
  }

  const int64_t n = imu::stencil_frames(fps);
  if (T > 2 * n) {
    const int64_t inner = T - 2 * n;
    const double scale = (fps / static_cast<double>(n)) * (fps / static_cast<double>(n)) / core::kModelAccScale;
    for (int l = 0; l < core::kNumImuLocations; ++l) {
      const auto& site = sites[static_cast<size_t>(l)];
      auto p = joints.select(2, site.bone_joint);  // [B, T, 3]
      if (site.child_joint >= 0) p = p + site.along_bone * (joints.select(2, site.child_joint) - p);
      p = p + torch::matmul(R_meas.select(2, l), vec3(site.offset_bone_m, o));
      const auto a_dec = (p.narrow(1, 0, inner) - 2 * p.narrow(1, n, inner) + p.narrow(1, 2 * n, inner)) * scale;
      const auto a_meas = acc_meas.select(2, l).narrow(1, n, inner) / core::kModelAccScale;
      const auto wl = w.select(2, l), vl = valid.select(2, l);
      const auto w_acc = wl.narrow(1, n, inner) * vl.narrow(1, 0, inner) * vl.narrow(1, 2 * n, inner);
      out.acc = out.acc + ((a_dec - a_meas).pow(2).sum(-1) * w_acc).mean(1);
    }
  }
  return out;
}

}  // namespace

EnergyTerms energy_terms(const at::Tensor& joints, const at::Tensor& imu, const at::Tensor& active, double fps) {
  return compute_terms(joints, imu, active, fps, true);
}

at::Tensor energy(const at::Tensor& joints, const at::Tensor& imu, const at::Tensor& active, double fps,
                  const RefineConfig& cfg) {
  const auto t = compute_terms(joints, imu, active, fps, cfg.lambda_facing > 0);
  return cfg.lambda_acc * t.acc + cfg.lambda_ori * t.ori + cfg.lambda_facing * t.facing;
}

at::Tensor smoothness(const at::Tensor& joints, const at::Tensor& start, double fps) {
  if (joints.dim() != 4 || joints.size(2) < core::kBodyJoints || joints.size(3) != 3 ||
      start.sizes() != joints.sizes()) {
    std::ostringstream m;
    m << "refine: smoothness needs joints and start of the same shape [B, T, 22, 3], got " << joints.sizes() << " and "
      << start.sizes();
    throw std::invalid_argument(m.str());
  }
  if (!(fps > 0)) throw std::invalid_argument("refine: fps must be > 0");
  const int64_t T = joints.size(1);
  if (T < 3) return torch::zeros({joints.size(0)}, joints.options());
  const auto d = (joints - start.to(joints.options())).narrow(2, 0, core::kBodyJoints);
  const auto a =
      (d.narrow(1, 0, T - 2) - 2 * d.narrow(1, 1, T - 2) + d.narrow(1, 2, T - 2)) * (fps * fps / core::kModelAccScale);
  return a.pow(2).sum(-1).mean({1, 2});
}

void RefineStats::add(const RefineStats& o) {
  windows += o.windows;
  evaluations += o.evaluations;
  energy_before += o.energy_before;
  energy_after += o.energy_after;
  seconds += o.seconds;
}

nlohmann::json RefineStats::to_json() const {
  const double n = windows > 0 ? static_cast<double>(windows) : 1.0;
  return {{"windows", windows},
          {"evaluations", evaluations},
          {"energy_before_per_window", energy_before / n},
          {"energy_after_per_window", energy_after / n},
          {"seconds", seconds},
          {"ms_per_window", 1000.0 * seconds / n}};
}

at::Tensor refine_latents(const JointDecoder& decode, const at::Tensor& latents0, const at::Tensor& imu,
                          const at::Tensor& active, double fps, const RefineConfig& cfg, RefineStats* stats) {
  cfg.validate();
  const auto t0 = std::chrono::steady_clock::now();
  torch::AutoGradMode grad_on(true);
  auto z = latents0.detach().clone().set_requires_grad(true);
  auto opts = torch::optim::LBFGSOptions(cfg.lr)
                  .max_iter(cfg.max_iters)
                  .tolerance_change(cfg.tolerance_change)
                  .history_size(cfg.history);
  if (cfg.strong_wolfe) opts.line_search_fn("strong_wolfe");
  torch::optim::LBFGS opt({z}, opts);
  at::Tensor start;  // the decoding the smoothness term measures changes from
  if (cfg.lambda_smooth > 0) {
    torch::NoGradGuard ng;
    start = decode(latents0.detach());
  }
  auto total = [&](const at::Tensor& latents) {
    const auto joints = decode(latents);
    auto e = energy(joints, imu, active, fps, cfg);
    if (start.defined()) e = e + cfg.lambda_smooth * smoothness(joints, start, fps);
    return e.sum();
  };
  int64_t evaluations = 0;
  double before = 0;
  auto closure = [&]() -> at::Tensor {
    opt.zero_grad();
    auto e = total(z);
    e.backward();
    if (evaluations++ == 0) before = e.item<double>();
    return e;
  };
  opt.step(closure);
  auto out = z.detach();
  if (stats) {
    torch::NoGradGuard ng;
    stats->windows = latents0.size(0);
    stats->evaluations = evaluations;
    stats->energy_before = before;
    stats->energy_after = total(out).item<double>();
    stats->seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  }
  return out;
}

FrozenParameters::FrozenParameters(torch::nn::Module& module) {
  for (auto& p : module.parameters()) {
    params_.push_back(p);
    flags_.push_back(p.requires_grad());
    p.set_requires_grad(false);
  }
}

FrozenParameters::~FrozenParameters() {
  for (size_t i = 0; i < params_.size(); ++i) params_[i].set_requires_grad(flags_[i]);
}

}  // namespace ego4o::refine
