// Capture model directories: writing, loading in one call, and inference to normalised features.
#include "pipeline/capture/capture_model.h"

#include <torch/torch.h>
#include <torch/version.h>

#include <cstdio>
#include <filesystem>
#include <fstream>

#include "pipeline/capture/inputs.h"
#include "pipeline/core/npy.h"
#include "pipeline/model/recover.h"
#include "pipeline/model/vqvae.h"
#include "pipeline/model/vqvae_io.h"

namespace ego4o::capture {

namespace fs = std::filesystem;
using nlohmann::json;

std::string to_string(CaptureKind kind) { return kind == CaptureKind::kEncoder ? "encoder" : "baseline"; }

int64_t CaptureModel::parameter_count() const {
  if (kind == CaptureKind::kEncoder) return encoder ? encoder->parameter_count() : 0;
  return baseline ? baseline->parameter_count() : 0;
}

std::string file_fnv1a64(const std::string& file) {
  std::ifstream in(file, std::ios::binary);
  if (!in) throw std::runtime_error(file + ": cannot open");
  uint64_t h = 14695981039346656037ull;
  char buf[1 << 16];
  while (in) {
    in.read(buf, sizeof buf);
    for (std::streamsize i = 0; i < in.gcount(); ++i) {
      h ^= static_cast<unsigned char>(buf[i]);
      h *= 1099511628211ull;
    }
  }
  char hex[17];
  std::snprintf(hex, sizeof hex, "%016llx", static_cast<unsigned long long>(h));
  return hex;
}

namespace {

json read_json(const fs::path& file) {
  std::ifstream f(file);
  if (!f) throw std::runtime_error(file.string() + ": missing (not a complete model directory)");
  try {
    return json::parse(f);
  } catch (const json::exception& e) {
    throw std::runtime_error(file.string() + ": not valid JSON: " + e.what());
  }
}

void write_json(const fs::path& file, const json& j) {
  std::ofstream f(file);
  f << j.dump(2) << "\n";
  f.close();  // the last flush can fail (a full disk): checked after it
  if (!f) throw std::runtime_error(file.string() + ": write failed");
}

std::vector<float> stats_vector(const at::Tensor& t, const char* what) {
  const auto c = t.detach().to(torch::kFloat).contiguous().view({-1});
  if (c.numel() != 263) throw std::invalid_argument(std::string(what) + " must have 263 values");
  return {c.data_ptr<float>(), c.data_ptr<float>() + c.numel()};
}

// Copies the regular files of a complete VQ-VAE directory (not its checkpoint folder).
void copy_vqvae_dir(const fs::path& src, const fs::path& dst) {
  fs::remove_all(dst);
  fs::create_directories(dst);
  for (const auto& e : fs::directory_iterator(src)) {
    if (e.is_regular_file()) fs::copy_file(e.path(), dst / e.path().filename(), fs::copy_options::overwrite_existing);
  }
}

}  // namespace

void save_encoder_model(const std::string& dir_str, MultiModalEncoderImpl& encoder, const model::LoadedVqvae& vq,
                        const json& training) {
  const fs::path dir(dir_str);
  fs::create_directories(dir / kEncoderSubdir);
  fs::remove(dir / kCaptureInfoFile);  // a half-written directory must not look complete
  save_encoder_config(encoder.config(), (dir / kEncoderSubdir / "config.yaml").string());
  model::save_module_weights(encoder, (dir / kEncoderSubdir / "weights.pt").string());

  const fs::path vq_dst = dir / kVqvaeSubdir;
  const bool copy = !vq.dir.empty() && fs::exists(fs::path(vq.dir) / model::kVqvaeInfoFile) &&
                    fs::weakly_canonical(vq.dir) != fs::weakly_canonical(vq_dst);
  if (copy) {
    copy_vqvae_dir(vq.dir, vq_dst);
  } else if (vq.dir.empty() || fs::weakly_canonical(vq.dir) != fs::weakly_canonical(vq_dst)) {
    const json training_of_vq =
        vq.info.is_object() && vq.info.contains("training") ? vq.info["training"] : json::object();
    model::save_vqvae(vq_dst.string(), *vq.model, vq.mean, vq.std, training_of_vq);
  }

  json info;
  info["format"] = "ego4o-model";
  info["format_version"] = 1;
  info["kind"] = "encoder";
  info["encoder"] = {{"config", std::string(kEncoderSubdir) + "/config.yaml"},
                     {"weights", std::string(kEncoderSubdir) + "/weights.pt"},
                     {"parameters", encoder.parameter_count()},
                     {"codebook_size", encoder.codebook_size()},
                     {"slots", 6},
                     {"frames_per_token", kFramesPerToken},
                     {"token_values", kTokenValues},
                     {"token_layout",
                      "text 0, image 1, slot s of step t at 2 + 6t + s; slot 0 root (zeros), 1 H, 2 LW, "
                      "3 RW, 4 LP, 5 RP; per slot 4 frames x (acc/30 (3), R first two rows (6))"}};
  json cfg;
  encoder_config_to_json(encoder.config(), cfg);
  info["encoder"]["config_values"] = cfg;
  info["vqvae"] = {{"dir", kVqvaeSubdir},
                   {"source", vq.dir},
                   {"kind", vq.model->kind()},
                   {"weights_fnv1a64", file_fnv1a64((vq_dst / model::kVqvaeWeightsFile).string())}};
  info["libtorch"] = TORCH_VERSION;
  info["training"] = training;
  write_json(dir / kCaptureInfoFile, info);
}

void save_baseline_model(const std::string& dir_str, ImuPoserBaselineImpl& baseline, const at::Tensor& mean,
                         const at::Tensor& std, const json& training) {
  const fs::path dir(dir_str);
  fs::create_directories(dir);
  fs::remove(dir / kCaptureInfoFile);
  save_baseline_config(baseline.config(), (dir / "config.yaml").string());
  model::save_module_weights(baseline, (dir / "weights.pt").string());
  core::write_npy_f32((dir / "mean.npy").string(), {263}, stats_vector(mean, "mean"));
  core::write_npy_f32((dir / "std.npy").string(), {263}, stats_vector(std, "std"));
  json info;
  info["format"] = "ego4o-model";
  info["format_version"] = 1;
  info["kind"] = "baseline";
  info["architecture"] = "imuposer-bilstm";
  info["output"] = "normalised HumanML3D 263-d features per frame (recover_from_ric gives the joints)";
  info["parameters"] = baseline.parameter_count();
  json cfg;
  baseline_config_to_json(baseline.config(), cfg);
  info["config"] = cfg;
  info["files"] = {{"config", "config.yaml"}, {"weights", "weights.pt"}, {"mean", "mean.npy"}, {"std", "std.npy"}};
  info["libtorch"] = TORCH_VERSION;
  info["training"] = training;
  write_json(dir / kCaptureInfoFile, info);
}

std::shared_ptr<CaptureModel> load_capture_model(const std::string& dir_str) {
  const fs::path dir(dir_str);
  const fs::path info_file = dir / kCaptureInfoFile;
  auto m = std::make_shared<CaptureModel>();
  m->dir = dir_str;
  m->info = read_json(info_file);
  std::string kind, vq_rel = kVqvaeSubdir;
  try {
    kind = m->info.value("kind", "");
    if (m->info.contains("vqvae") && m->info["vqvae"].is_object()) vq_rel = m->info["vqvae"].value("dir", vq_rel);
  } catch (const nlohmann::json::exception& e) {  // a kind that is not a string, a model.json that is not an object
    throw std::runtime_error(info_file.string() + ": " + e.what());
  }
  if (kind == "encoder") {
    m->kind = CaptureKind::kEncoder;
    m->vqvae_dir = (dir / vq_rel).string();
    auto vq = model::load_vqvae(m->vqvae_dir);
    if (vq.model->num_parts() != 6) {
      throw std::runtime_error(m->vqvae_dir + ": the encoder needs a six-part VQ-VAE, this one has " +
                               std::to_string(vq.model->num_parts()) + " part(s)");
    }
    for (auto& p : vq.model->parameters()) p.set_requires_grad(false);
    m->vqvae = vq.model;
    m->mean = vq.mean;
    m->std = vq.std;
    m->encoder_config = load_encoder_config((dir / kEncoderSubdir / "config.yaml").string());
    m->code_temperature = m->encoder_config.code_temperature;
    m->encoder = MultiModalEncoder(m->encoder_config, vq.model->codebook_size());
    model::load_module_weights(*m->encoder, (dir / kEncoderSubdir / "weights.pt").string());
    m->encoder->eval();
  } else if (kind == "baseline") {
    m->kind = CaptureKind::kBaseline;
    m->baseline_config = load_baseline_config((dir / "config.yaml").string());
    m->baseline = ImuPoserBaseline(m->baseline_config);
    model::load_module_weights(*m->baseline, (dir / "weights.pt").string());
    m->baseline->eval();
    m->mean = model::read_feature_stats((dir / "mean.npy").string(), false);
    m->std = model::read_feature_stats((dir / "std.npy").string(), true);
  } else {
    throw std::runtime_error(info_file.string() + ": kind '" + kind +
                             "' is not a capture model (expected 'encoder' or 'baseline')");
  }
  return m;
}

std::string find_vqvae_dir(const std::string& dir_str) {
  const fs::path dir(dir_str);
  const json info = read_json(dir / kCaptureInfoFile);
  const std::string kind = info.value("kind", "");
  if (kind.rfind("vqvae", 0) == 0) return dir_str;
  if (kind == "encoder") {
    std::string rel = kVqvaeSubdir;
    if (info.contains("vqvae") && info["vqvae"].is_object()) rel = info["vqvae"].value("dir", rel);
    return (dir / rel).string();
  }
  throw std::runtime_error((dir / kCaptureInfoFile).string() + ": kind '" + kind + "' holds no VQ-VAE");
}

at::Tensor latents_from_logits(const model::VqvaeImpl& vqvae, const at::Tensor& logits, CodeDecoding decoding,
                               double temperature) {
  if (!(temperature > 0)) throw std::invalid_argument("latents_from_logits: temperature must be > 0");
  const auto scaled = temperature == 1.0 ? logits : logits / temperature;
  switch (decoding) {
    case CodeDecoding::kArgmax:
      return vqvae.dequantize(argmax_codes(logits));
    case CodeDecoding::kSample:
      return vqvae.dequantize(sampled_codes(scaled));
    case CodeDecoding::kExpected:
      return codes_to_latents(torch::softmax(scaled, -1), vqvae);
  }
  throw std::logic_error("latents_from_logits: unknown decoding");
}

CodeDecoding parse_code_decoding(const std::string& name) {
  if (name == "argmax") return CodeDecoding::kArgmax;
  if (name == "sample") return CodeDecoding::kSample;
  if (name == "expected") return CodeDecoding::kExpected;
  throw std::invalid_argument("code decoding '" + name + "': expected argmax, sample or expected");
}

std::string to_string(CodeDecoding d) {
  switch (d) {
    case CodeDecoding::kArgmax:
      return "argmax";
    case CodeDecoding::kSample:
      return "sample";
    case CodeDecoding::kExpected:
      return "expected";
  }
  return "?";
}

namespace {
// Puts modules in eval mode for its lifetime and gives each its own mode back, also when inference throws.
class EvalMode {
 public:
  explicit EvalMode(std::vector<torch::nn::Module*> modules) : modules_(std::move(modules)) {
    for (auto* m : modules_) {
      training_.push_back(m->is_training());
      m->eval();
    }
  }
  ~EvalMode() {
    for (size_t i = 0; i < modules_.size(); ++i) modules_[i]->train(training_[i]);
  }
  EvalMode(const EvalMode&) = delete;
  EvalMode& operator=(const EvalMode&) = delete;

 private:
  std::vector<torch::nn::Module*> modules_;
  std::vector<bool> training_;
};

// The encoder over the whole window, then the decoder over all codes (tail_frames == 0) or only the codes
// the last tail_frames frames depend on (VqvaeConfig::decoder_context_codes). -> normalised features.
at::Tensor encoder_features(CaptureModel& m, const at::Tensor& imu, const at::Tensor& active, CodeDecoding decoding,
                            const at::Tensor& text, const at::Tensor& image, int64_t tail_frames) {
  if (!m.encoder || !m.vqvae) throw std::logic_error("predict_features: encoder model not loaded");
  const EvalMode eval_mode({m.encoder.ptr().get(), m.vqvae.get()});
  auto logits = m.encoder->forward(build_imu_tokens(imu, active), text, image);  // [B, P, T', K]
  if (tail_frames > 0) {
    const auto& vc = m.vqvae->config();
    const int64_t fpc = vc.frames_per_code();
    const int64_t need = (tail_frames + fpc - 1) / fpc + vc.decoder_context_codes();
    const int64_t have = logits.size(2);
    if (need < have) logits = logits.narrow(2, have - need, need);
  }
  auto out = m.vqvae->decode_latents(latents_from_logits(*m.vqvae, logits, decoding, m.code_temperature));
  return tail_frames > 0 ? out.narrow(1, out.size(1) - tail_frames, tail_frames) : out;
}
}  // namespace

at::Tensor predict_features(CaptureModel& m, const at::Tensor& imu, const at::Tensor& active, CodeDecoding decoding,
                            const at::Tensor& text, const at::Tensor& image) {
  torch::NoGradGuard ng;
  if (m.kind == CaptureKind::kEncoder) return encoder_features(m, imu, active, decoding, text, image, 0);
  if (!m.baseline) throw std::logic_error("predict_features: baseline model not loaded");
  const EvalMode eval_mode({m.baseline.ptr().get()});
  return m.baseline->forward(build_baseline_inputs(imu, active));
}

at::Tensor predict_features_refined(CaptureModel& m, const at::Tensor& imu, const at::Tensor& active,
                                    CodeDecoding decoding, double fps, const refine::RefineConfig& cfg,
                                    refine::RefineStats* stats) {
  if (m.kind != CaptureKind::kEncoder || !m.encoder || !m.vqvae) {
    throw std::logic_error(
        "refinement needs an encoder model: it optimises the VQ-VAE latent, which a baseline has not");
  }
  const EvalMode eval_mode({m.encoder.ptr().get(), m.vqvae.get()});
  at::Tensor z0;
  {
    torch::NoGradGuard ng;
    z0 = latents_from_logits(*m.vqvae, m.encoder->forward(build_imu_tokens(imu, active)), decoding, m.code_temperature);
  }
  const auto mean = m.mean.to(torch::kFloat), stdv = m.std.to(torch::kFloat);
  refine::FrozenParameters frozen(*m.vqvae);
  refine::JointDecoder decode = [&](const at::Tensor& z) {
    return model::recover_from_ric(model::denormalise_features(m.vqvae->decode_latents(z), mean, stdv));
  };
  refine::RefineStats st;
  const auto z = refine::refine_latents(decode, z0, imu, active, fps, cfg, &st);
  if (stats) stats->add(st);
  torch::NoGradGuard ng;
  return m.vqvae->decode_latents(z);
}

at::Tensor predict_features_tail(CaptureModel& m, const at::Tensor& imu, const at::Tensor& active, int64_t tail_frames,
                                 CodeDecoding decoding) {
  torch::NoGradGuard ng;
  if (m.kind != CaptureKind::kEncoder || !m.encoder || !m.vqvae) {
    throw std::logic_error("predict_features_tail: needs a loaded encoder model");
  }
  if (tail_frames <= 0 || tail_frames > imu.size(1)) {
    throw std::invalid_argument("predict_features_tail: tail_frames must be in [1, frames]");
  }
  return encoder_features(m, imu, active, decoding, at::Tensor(), at::Tensor(), tail_frames);
}

}  // namespace ego4o::capture
