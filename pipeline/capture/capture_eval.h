// Evaluation of capture models per IMU setup, of a VQ-VAE's reconstruction, and the joint dump writer (libtorch).
#pragma once

#include <ATen/core/Tensor.h>

#include <cstdint>
#include <fstream>
#include <functional>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "pipeline/capture/capture_model.h"
#include "pipeline/capture/imu_setups.h"
#include "pipeline/refine/refine.h"

namespace ego4o::core {
class PoseMetrics;
}
namespace ego4o::dataset {
struct Split;
}
namespace ego4o::model {
class VqvaeImpl;
}

namespace ego4o::capture {

// Pooled pose metrics of a group of windows (conventions.md "Metrics", core::PoseMetrics) on the 22 joints
// of recover_from_ric(de-normalised prediction) against the dataset's GT joints.
struct PoseSummary {
  std::string name;        // setup ("LW+RW", "all"), "mean-24", a description, "all windows"
  core::ImuMask mask = 0;  // setups only
  int64_t windows = 0;
  long frames = 0;
  double mpjpe_mm = 0;         // root-relative (the paper's MPJPE)
  double pa_mpjpe_mm = 0;      // per-frame similarity Procrustes
  double global_mpjpe_mm = 0;  // no alignment
  double jitter_km_s3 = 0;     // prediction, real fps
  double gt_jitter_km_s3 = 0;
  double root_drift_m_per_s = 0;
  double feature_mse = 0;  // normalised features vs GT (a model-space diagnostic)
};
PoseSummary summarise(const core::PoseMetrics& m, const std::string& name, int64_t windows);
nlohmann::json to_json(const PoseSummary& s);

struct CaptureEvalOptions {
  std::vector<ImuSetup> setups = training_setups();  // the 24 and all five; every window runs under each
  bool noisy = false;  // evaluate on imu_noisy (the split must have it) instead of clean imu
  int64_t batch = 32;
  int64_t max_windows = 0;  // > 0: an evenly spaced subset of this many windows (the same for every setup)
  CodeDecoding decoding = CodeDecoding::kArgmax;
  std::string dump_dir;       // non-empty: write one dump per setup there (CaptureDumpWriter)
  bool log_progress = false;  // one spdlog line per setup
  // Set: the encoder's latents are refined against each window's active IMUs before decoding
  // (predict_features_refined; an encoder model only).
  std::optional<refine::RefineConfig> refine;
  // Test-time mirror averaging: every window is also predicted from its left/right mirror (mirror_imu, the
  // active set mirrored too, refined against the mirrored IMUs when refining), those joints are mirrored back
  // and averaged with the direct prediction's. Twice the compute. feature_mse stays the direct prediction's.
  bool mirror = false;
};

struct CaptureReport {
  std::string model;            // kind / description of what was evaluated
  std::string decoding;         // the encoder's code decoding (argmax | expected | sample); empty for the baseline
  double code_temperature = 0;  // what the encoder's logits were divided by; 0 for argmax and the baseline
  bool noisy = false;
  bool mirror = false;  // CaptureEvalOptions::mirror
  double fps = 0;
  int64_t windows = 0;  // per setup
  int frames = 0;       // per window
  double seconds = 0;
  std::vector<PoseSummary> setups;        // in the order asked
  std::optional<PoseSummary> mean_paper;  // unweighted mean over the evaluated setups of the 24 ("mean-24" when all)
  std::optional<PoseSummary> all_five;    // the "all" setup, when evaluated
  std::optional<refine::RefineConfig> refine;  // when the latents were refined
  refine::RefineStats refine_stats;            // over every setup and window (and its mirror)
  nlohmann::json to_json() const;
  std::string to_markdown() const;  // one row per setup, then the mean and all five
};

// Predicts normalised features [B, T, 263] for raw imu [B, T, 5, 12] under `active` [B, 5]; `windows` are
// the split indices of the batch (for oracles in tests).
using FeaturePredictor =
    std::function<at::Tensor(const at::Tensor& imu, const at::Tensor& active, const std::vector<int64_t>& windows)>;

// Every selected window under every setup. Frames are cut to a multiple of the model's token step (148 stay 148).
CaptureReport evaluate_capture(CaptureModel& model, const dataset::Split& split, double fps,
                               const CaptureEvalOptions& options = {});
CaptureReport evaluate_capture(const FeaturePredictor& predict, const at::Tensor& mean, const at::Tensor& std,
                               int frames_multiple, const dataset::Split& split, double fps,
                               const CaptureEvalOptions& options, const std::string& model_name = "predictor");

// VQ-VAE alone: encode -> quantise -> decode of the GT features (normalised with mean/std, the VQ-VAE's), the
// same pose metrics overall and per description, plus the fraction of each part's codes used on the split.
struct ReconEvalOptions {
  int64_t batch = 64;
  int64_t max_windows = 0;  // > 0: an evenly spaced subset
  std::string dump_dir;     // non-empty: one dump named "recon"
  // Diagnostic: decode the encoder's continuous latents, bypassing the quantiser, to split the error between
  // the codebook and the convolutional autoencoder around it.
  bool continuous_latents = false;
};
struct ReconReport {
  double fps = 0;
  int64_t windows = 0;
  int frames = 0;
  double seconds = 0;
  PoseSummary overall;
  std::vector<PoseSummary> per_description;  // sorted by description id; name = its label, unique ("label #id")
  std::vector<double> codes_used;            // per part: distinct codes used / codebook size
  bool continuous_latents = false;           // decoded without the quantiser (ReconEvalOptions)
  nlohmann::json to_json() const;
  std::string to_markdown() const;
};
ReconReport evaluate_reconstruction(model::VqvaeImpl& vqvae, const at::Tensor& mean, const at::Tensor& std,
                                    const dataset::Split& split, const std::vector<std::string>& descriptions,
                                    double fps, const ReconEvalOptions& options = {});

// Joint dumps, one pair of files per setup (for plots and external scoring):
//   <dir>/<name>.json  {"format": "ego4o-joint-dump", "version": 1, "name": <setup>, "mask": <5-bit mask>,
//                       "fps": 30, "windows": N, "frames": T, "joints": 22, "window_ids": [split indices],
//                       "data": "<name>.f32", "layout": "...", "units": "m", "frame": "..."}
//   <dir>/<name>.f32   float32 little-endian, C order [N][2][T][22][3]: for window i, [i][0] the ground truth,
//                      [i][1] the prediction; aligned global frame of the dataset (Y up, metres).
// The header is written by close() (and the destructor), so its presence and "windows" describe a complete file.
class CaptureDumpWriter {
 public:
  CaptureDumpWriter(const std::string& dir, const std::string& name, core::ImuMask mask, double fps, int frames);
  ~CaptureDumpWriter();
  CaptureDumpWriter(const CaptureDumpWriter&) = delete;
  CaptureDumpWriter& operator=(const CaptureDumpWriter&) = delete;

  // gt and pred [T, 22, 3] float (any device/dtype; converted).
  void add(int64_t window_id, const at::Tensor& gt, const at::Tensor& pred);
  void close();

 private:
  std::string dir_, name_;
  core::ImuMask mask_;
  double fps_;
  int frames_;
  std::ofstream data_;
  std::vector<int64_t> ids_;
  bool closed_ = false;
};

// Reads a dump back (tests, tools): header and data [N, 2, T, 22, 3]. Throws std::runtime_error naming the file.
struct JointDump {
  nlohmann::json header;
  at::Tensor data;
};
JointDump read_joint_dump(const std::string& json_file);

}  // namespace ego4o::capture
