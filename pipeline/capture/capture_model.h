// Capture model directories (encoder + its VQ-VAE, or the baseline): save, load in one call, and predict features
// (libtorch).
#pragma once

#include <ATen/core/Tensor.h>

#include <memory>
#include <nlohmann/json.hpp>
#include <string>

#include "pipeline/capture/baseline.h"
#include "pipeline/capture/capture_config.h"
#include "pipeline/capture/encoder.h"
#include "pipeline/refine/refine.h"

namespace ego4o::model {
class VqvaeImpl;
struct LoadedVqvae;
}  // namespace ego4o::model

namespace ego4o::capture {

// An encoder model directory (what `ego4o train encoder` writes and `ego4o eval capture|recon --model` read):
//   MODEL_DIR/model.json         written last (its presence marks a complete directory):
//                                {"format": "ego4o-model", "kind": "encoder", "encoder": {"config":
//                                "encoder/config.yaml", "weights": "encoder/weights.pt"}, "vqvae": {"dir": "vqvae",
//                                "source": <the VQ-VAE trained against>, "weights_fnv1a64": ...}, sizes, parameter
//                                count, "training": provenance (dataset manifest sha256, steps, seconds, final
//                                metrics)}
//   MODEL_DIR/encoder/config.yaml  every EncoderConfig key        MODEL_DIR/encoder/weights.pt  the module
//   MODEL_DIR/vqvae/             a complete VQ-VAE directory (vqvae_io.h), copied byte for byte: the frozen decoder,
//                                the codebooks and the feature mean/std the encoder was trained against
//   MODEL_DIR/train.log, MODEL_DIR/checkpoint/ (while training; removed at the end unless kept)
// A baseline directory is flat: model.json (kind "baseline"), config.yaml, weights.pt, mean.npy, std.npy.
inline constexpr const char* kCaptureInfoFile = "model.json";
inline constexpr const char* kEncoderSubdir = "encoder";
inline constexpr const char* kVqvaeSubdir = "vqvae";

enum class CaptureKind { kEncoder, kBaseline };
std::string to_string(CaptureKind kind);  // "encoder" | "baseline"

// How the encoder turns logits into codes at inference (conventions.md: argmax; the code release samples).
// kExpected: the softmax-weighted mean of each part's codebook vectors (not in the paper; measured in
// docs/RESULTS.md: a model that is often unsure of the code gives a smoother, closer pose).
enum class CodeDecoding { kArgmax, kSample, kExpected };
CodeDecoding parse_code_decoding(const std::string& name);  // "argmax" | "sample" | "expected"; throws otherwise
std::string to_string(CodeDecoding decoding);
// The latents [B, P*d, T'] the decoder reads, from the encoder's logits [B, P, T', K] divided by
// `temperature` (> 0; EncoderConfig::code_temperature; argmax does not depend on it).
at::Tensor latents_from_logits(const model::VqvaeImpl& vqvae, const at::Tensor& logits, CodeDecoding decoding,
                               double temperature = 1.0);

// A loaded model, shared and read-only at inference (modules in eval mode).
struct CaptureModel {
  std::string dir;  // empty for a model that only lives in memory
  CaptureKind kind = CaptureKind::kEncoder;
  nlohmann::json info;   // model.json
  at::Tensor mean, std;  // [263] normalisation of the features the model predicts
  // kind == kEncoder
  EncoderConfig encoder_config;
  MultiModalEncoder encoder{nullptr};
  std::shared_ptr<model::VqvaeImpl> vqvae;  // frozen
  std::string vqvae_dir;
  // What every predict_* call divides the logits by: encoder_config.code_temperature at load; a caller may set
  // another (`eval capture --code-temperature`) before predicting.
  double code_temperature = 1.0;
  // kind == kBaseline
  BaselineConfig baseline_config;
  ImuPoserBaseline baseline{nullptr};

  // Frames must be a multiple of this (4 for the encoder's tokens, 1 for the baseline).
  int frames_multiple() const { return kind == CaptureKind::kEncoder ? 4 : 1; }
  int64_t parameter_count() const;  // the trained module (the frozen VQ-VAE not counted)
};

// imu [B, T, 5, 12] raw (dataset layout), active [B, 5] or [B, T, 5] 0/1 -> normalised features [B, T, 263],
// without gradients, modules in eval mode. text/image: optional CLIP features [B, 512] for the encoder.
at::Tensor predict_features(CaptureModel& model, const at::Tensor& imu, const at::Tensor& active,
                            CodeDecoding decoding = CodeDecoding::kArgmax, const at::Tensor& text = {},
                            const at::Tensor& image = {});

// The last `tail_frames` frames of predict_features (the encoder kind only): the encoder runs on the whole
// window (its attention sees every token), but the decoder only gets the codes those frames depend on
// (VqvaeConfig::decoder_context_codes), so the result equals predict_features(...).narrow(1, T - tail, tail)
// up to float rounding at a fraction of the decoder's cost. -> normalised features [B, tail_frames, 263].
at::Tensor predict_features_tail(CaptureModel& model, const at::Tensor& imu, const at::Tensor& active,
                                 int64_t tail_frames, CodeDecoding decoding = CodeDecoding::kArgmax);

// predict_features of the encoder kind with the runtime refinement (refine.h): the encoder's latents for
// `decoding`, refined by L-BFGS against the same imu/active (the energy sees only the active sensors), then
// decoded. fps is the imu's rate. `stats` (optional) accumulates the refinement's cost and energies.
// Throws std::logic_error for a baseline: it has no latent to refine.
at::Tensor predict_features_refined(CaptureModel& model, const at::Tensor& imu, const at::Tensor& active,
                                    CodeDecoding decoding, double fps, const refine::RefineConfig& cfg,
                                    refine::RefineStats* stats = nullptr);

// Writers (create the directory; model.json last). `training` goes to model.json's "training".
// save_encoder_model copies vqvae.dir when it is a complete VQ-VAE directory, else saves vqvae.model.
void save_encoder_model(const std::string& dir, MultiModalEncoderImpl& encoder, const model::LoadedVqvae& vqvae,
                        const nlohmann::json& training = nlohmann::json::object());
void save_baseline_model(const std::string& dir, ImuPoserBaselineImpl& baseline, const at::Tensor& mean,
                         const at::Tensor& std, const nlohmann::json& training = nlohmann::json::object());

// One call for either kind; throws std::runtime_error naming the file for anything missing or inconsistent.
std::shared_ptr<CaptureModel> load_capture_model(const std::string& dir);

// The VQ-VAE directory a model directory holds or is: DIR itself for a VQ-VAE (kind "vqvae-*"), DIR/vqvae
// for an encoder; throws std::runtime_error otherwise (a baseline has none). For `ego4o eval recon --model`.
std::string find_vqvae_dir(const std::string& dir);

// FNV-1a 64-bit of a file's bytes as 16 hex digits (provenance of the VQ-VAE weights in model.json).
std::string file_fnv1a64(const std::string& file);

}  // namespace ego4o::capture
