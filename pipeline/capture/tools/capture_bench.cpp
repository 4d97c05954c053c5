// Developer tool (not installed, EXCLUDE_FROM_ALL): parameter counts, forward time and training speed of the
// encoder/baseline presets on synthetic windows, and full train + evaluate runs on a built dataset. The product
// entry points are `ego4o train encoder|baseline` and `ego4o eval capture|recon` in daemon/.
//
//   ego4o_capture_bench speed [--root REPO]
//   ego4o_capture_bench train-encoder DATASET VQVAE_DIR CONFIG OUT_DIR [resume]
//   ego4o_capture_bench train-baseline DATASET CONFIG OUT_DIR [resume]
//   ego4o_capture_bench eval DATASET MODEL_DIR|mean [clean|noisy] [max_windows] [argmax|sample] [val|train]
//   ego4o_capture_bench check DATASET      (IMU axes and accelerations against the joints)
//   ego4o_capture_bench profile THREADS [VQVAE_DIR]
#include <torch/torch.h>

#include <spdlog/spdlog.h>

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <iostream>
#include <string>
#include <vector>

#include "pipeline/capture/capture_config.h"
#include "pipeline/capture/capture_eval.h"
#include "pipeline/capture/capture_model.h"
#include "pipeline/capture/encoder.h"
#include "pipeline/capture/inputs.h"
#include "pipeline/capture/train_capture.h"
#include "pipeline/dataset/dataset.h"
#include "pipeline/model/recover.h"
#include "pipeline/model/threads.h"
#include "pipeline/model/vqvae.h"
#include "pipeline/model/vqvae_io.h"

using namespace ego4o;
using namespace ego4o::capture;
namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

namespace {

double median_ms(const std::function<void()>& f, int runs) {
  for (int i = 0; i < 3; ++i) f();
  std::vector<double> t;
  for (int i = 0; i < runs; ++i) {
    const auto t0 = Clock::now();
    f();
    t.push_back(std::chrono::duration<double, std::milli>(Clock::now() - t0).count());
  }
  std::sort(t.begin(), t.end());
  return t[t.size() / 2];
}

dataset::Dataset synthetic(int64_t n, int64_t frames) {
  dataset::Dataset d;
  d.dir = "<synthetic>";
  d.mean.fill(0.f);
  d.std.fill(1.f);
  d.manifest_sha256 = "synthetic";
  auto& s = d.train;
  s.windows = n;
  s.frames = static_cast<int>(frames);
  auto raw = 0.2 * torch::randn({n, frames, 263});
  raw.select(2, 3).add_(0.9);
  const auto joints = model::recover_from_ric(raw).contiguous();
  const auto imu = torch::randn({n, frames, 5, 12}).contiguous();
  auto vec = [](const at::Tensor& x) {
    return std::vector<float>(x.data_ptr<float>(), x.data_ptr<float>() + x.numel());
  };
  s.features = vec(raw.contiguous());
  s.joints = vec(joints);
  s.imu = vec(imu);
  s.description_id.assign(n, 0);
  s.clip_id.assign(n, 0);
  s.subject.assign(n, "synthetic");
  s.start.assign(n, 0);
  s.mirrored.assign(n, false);
  return d;
}

model::LoadedVqvae fresh_vqvae(const std::string& config_file, const dataset::Dataset& d) {
  model::LoadedVqvae v;
  v.config = model::load_vqvae_config(config_file);
  v.model = model::make_vqvae(v.config);
  v.model->train();
  {
    torch::NoGradGuard ng;
    const auto f =
        torch::from_blob(const_cast<float*>(d.train.features.data()), {d.train.windows, d.train.frames, 263});
    v.model->forward(f.narrow(0, 0, std::min<int64_t>(64, d.train.windows)));
  }
  v.model->eval();
  v.mean = torch::zeros({263});
  v.std = torch::ones({263});
  return v;
}

int speed(const std::string& root) {
  model::set_compute_threads(2);
  torch::manual_seed(1);
  const auto paper = load_encoder_config(root + "/configs/model/encoder-paper.yaml");
  const auto cpu = load_encoder_config(root + "/configs/model/encoder-cpu.yaml");
  const auto base = load_baseline_config(root + "/configs/model/baseline-cpu.yaml");
  {
    MultiModalEncoder enc(paper, 4096);
    enc->eval();
    const auto tok = torch::randn({1, 37, 6, 36});
    c10::InferenceMode im;
    const double ms = median_ms([&] { enc->forward(tok); }, 10);
    auto vq = model::make_vqvae(model::load_vqvae_config(root + "/configs/model/vqvae-paper.yaml"));
    vq->eval();
    const auto codes = torch::randint(0, 4096, {1, 6, 37}, torch::kLong);
    const double ms_dec = median_ms([&] { vq->decode_indices(codes); }, 10);
    std::cout << "paper encoder: " << enc->parameter_count() << " parameters (K 4096); forward of one 148-frame "
              << "window (224 tokens) " << ms << " ms median; + paper VQ-VAE decode_indices " << ms_dec << " ms"
              << std::endl;
  }
  {
    MultiModalEncoder enc(cpu, 512);
    enc->eval();
    const auto tok = torch::randn({1, 37, 6, 36});
    c10::InferenceMode im;
    const double ms = median_ms([&] { enc->forward(tok); }, 10);
    auto vq = model::make_vqvae(model::load_vqvae_config(root + "/configs/model/vqvae-cpu.yaml"));
    vq->eval();
    const auto codes = torch::randint(0, 512, {1, 6, 37}, torch::kLong);
    const double ms_dec = median_ms([&] { vq->decode_indices(codes); }, 10);
    std::cout << "cpu encoder: " << enc->parameter_count() << " parameters (K 512); forward of one window " << ms
              << " ms; + cpu VQ-VAE decode " << ms_dec << " ms" << std::endl;
  }
  {
    ImuPoserBaseline net(base);
    net->eval();
    c10::InferenceMode im;
    const double ms = median_ms([&] { net->forward(torch::randn({1, 148, 60})); }, 10);
    std::cout << "baseline: " << net->parameter_count() << " parameters; forward of one window " << ms << " ms"
              << std::endl;
  }
  // Training speed at the cpu presets' batch on synthetic 148-frame windows (the real data has the same shapes).
  const auto d = synthetic(std::max(4 * cpu.train.batch, 128), 148);
  const auto vq = fresh_vqvae(root + "/configs/model/vqvae-cpu.yaml", d);
  const auto tmp = fs::temp_directory_path() / "ego4o_capture_bench";
  for (const bool slot : {false}) {
    auto c = cpu;
    c.slot_embedding = slot;
    c.train.steps = 16;
    c.train.log_every = 8;
    c.train.checkpoint_every = 0;
    CaptureTrainOptions o;
    o.out_dir = (tmp / "encoder").string();
    o.console = false;
    const auto r = train_encoder(c, vq, d, o);
    // Skip the first steps (allocations): time from the per-step loss timestamps is not kept, so rerun.
    std::cout << "cpu encoder training: batch " << c.train.batch << ", " << r.steps_per_s << " steps/s ("
              << r.steps_per_s * c.train.batch << " windows/s)" << std::endl;
    auto c0 = c;
    c0.lambda = 0;
    o.out_dir = (tmp / "encoder0").string();
    const auto r0 = train_encoder(c0, vq, d, o);
    std::cout << "  CE only (lambda 0, no decoder pass): " << r0.steps_per_s << " steps/s" << std::endl;
  }
  {
    auto c = base;
    c.train.steps = 16;
    c.train.log_every = 8;
    c.train.checkpoint_every = 0;
    CaptureTrainOptions o;
    o.out_dir = (tmp / "baseline").string();
    o.console = false;
    const auto r = train_baseline(c, d, o);
    std::cout << "baseline training: batch " << c.train.batch << ", " << r.steps_per_s << " steps/s" << std::endl;
  }
  fs::remove_all(tmp);
  return 0;
}

// Forward and backward times of the cpu encoder at its training batch, by part of the network.
int profile(const std::string& root, int threads, const std::string& vq_dir) {
  model::set_compute_threads(threads);
  torch::manual_seed(1);
  auto cpu = load_encoder_config(root + "/configs/model/encoder-cpu.yaml");
  const int64_t b = cpu.train.batch;  // the baseline preset has the same batch
  MultiModalEncoder enc(cpu, 512);
  enc->train();
  const auto tok = torch::randn({b, 37, 6, 36});
  const auto codes = torch::randint(0, 512, {b, 6, 37}, torch::kLong);
  const double fwd = median_ms(
      [&] {
        torch::NoGradGuard ng;
        enc->forward(tok);
      },
      5);
  const double fb = median_ms(
      [&] {
        auto l = torch::nn::functional::cross_entropy(enc->forward(tok).reshape({-1, 512}), codes.reshape({-1}));
        l.backward();
      },
      5);
  auto layer = torch::nn::TransformerEncoderLayer(
      torch::nn::TransformerEncoderLayerOptions(cpu.d_model, cpu.heads).dim_feedforward(cpu.ffn1).dropout(0.1));
  const auto x = torch::randn({224, b, cpu.d_model}, torch::requires_grad());
  const double l_f = median_ms(
      [&] {
        torch::NoGradGuard ng;
        layer(x);
      },
      5);
  const double l_fb = median_ms([&] { layer(x).sum().backward(); }, 5);
  auto mha = torch::nn::MultiheadAttention(torch::nn::MultiheadAttentionOptions(cpu.d_model, cpu.heads).dropout(0.1));
  const double a_fb = median_ms([&] { std::get<0>(mha(x, x, x)).sum().backward(); }, 5);
  auto lin1 = torch::nn::Linear(cpu.d_model, cpu.ffn1), lin2 = torch::nn::Linear(cpu.ffn1, cpu.d_model);
  const double f_fb = median_ms([&] { lin2(torch::relu(lin1(x))).sum().backward(); }, 5);
  std::cout << "threads " << threads << ", batch " << b << ": encoder forward " << fwd << " ms, forward+backward " << fb
            << " ms; one layer d " << cpu.d_model << ": forward " << l_f << " ms, f+b " << l_fb << " ms (attention f+b "
            << a_fb << " ms, FFN f+b " << f_fb << " ms)" << std::endl;
  if (!vq_dir.empty()) {
    auto vq = model::load_vqvae(vq_dir);
    for (auto& p : vq.model->parameters()) p.set_requires_grad(false);
    const int64_t k = vq.model->codebook_size();
    MultiModalEncoder e2(cpu, k);
    e2->train();
    const auto target = torch::randn({b, 148, 263});
    const double enc_ms = median_ms(
        [&] {
          auto l =
              torch::nn::functional::cross_entropy(e2->forward(tok).reshape({-1, k}), codes.remainder(k).reshape({-1}));
          l.backward();
        },
        3);
    const double dec_ms = median_ms(
        [&] {
          auto logits = torch::randn({b, 6, 37, k}, torch::requires_grad());
          auto dec = vq.model->decode_latents(codes_to_latents(gumbel_softmax_hard(logits, 1.0), *vq.model));
          torch::mse_loss(dec, target).backward();
        },
        3);
    const double dec_f = median_ms(
        [&] {
          torch::NoGradGuard ng;
          vq.model->decode_indices(codes.remainder(k));
        },
        3);
    std::cout << "training step parts at batch " << b << ": encoder f+b (CE) " << enc_ms << " ms; Gumbel + decoder f+b "
              << dec_ms << " ms (decoder forward alone " << dec_f << " ms), VQ-VAE width " << vq.config.width
              << std::endl;
  }
  for (int h : {512, 256, 128}) {
    auto c = default_baseline_config();
    c.hidden = h;
    ImuPoserBaseline net(c);
    net->train();
    const auto in = torch::randn({b, 148, 60});
    const double ms = median_ms([&] { net->forward(in).pow(2).mean().backward(); }, 3);
    std::cout << "baseline hidden " << h << " (" << net->parameter_count() << " parameters): forward+backward at batch "
              << b << " " << ms << " ms" << std::endl;
  }
  return 0;
}

// Sanity of a dataset's IMU tensors against its joints: bone directions vs sensor axes, accelerations vs the
// second difference of the joints near the sites (conventions.md "IMUs").
int check(const std::string& ds_dir) {
  const auto d = dataset::load_dataset(ds_dir);
  const auto& s = d.val;
  const int64_t n = s.windows, t = s.frames;
  const auto imu = torch::from_blob(const_cast<float*>(s.imu.data()), {n, t, 5, 12});
  const auto j = torch::from_blob(const_cast<float*>(s.joints.data()), {n, t, 22, 3});
  const auto r = imu.narrow(-1, 3, 9).reshape({n, t, 5, 3, 3});
  auto unit = [](const at::Tensor& v) { return v / v.norm(2, -1, true); };
  auto dotm = [](const at::Tensor& a, const at::Tensor& b) { return (a * b).sum(-1).mean().item<double>(); };
  const auto col = [&](int loc, int axis) { return r.select(2, loc).select(-1, axis); };  // R e_axis
  std::cout << "LW  R e_x . forearm " << dotm(col(1, 0), unit(j.select(2, 20) - j.select(2, 18))) << "\n";
  std::cout << "RW -R e_x . forearm " << dotm(-col(2, 0), unit(j.select(2, 21) - j.select(2, 19))) << "\n";
  std::cout << "LP -R e_y . thigh   " << dotm(-col(3, 1), unit(j.select(2, 4) - j.select(2, 1))) << "\n";
  std::cout << "H   R e_y . neck->head " << dotm(col(0, 1), unit(j.select(2, 15) - j.select(2, 12))) << "\n";
  const auto fps = d.fps;
  for (auto [loc, joint] : std::vector<std::pair<int, int>>{{0, 15}, {1, 20}, {3, 1}}) {
    const auto p = j.select(2, joint);
    const auto a = (p.narrow(1, 2, t - 2) - 2 * p.narrow(1, 1, t - 2) + p.narrow(1, 0, t - 2)) * fps * fps;
    const auto m = imu.select(2, loc).narrow(-1, 0, 3).narrow(1, 1, t - 2);
    const auto c = torch::stack({a.reshape({-1}), m.reshape({-1})});
    std::cout << "loc " << loc << " acc std " << m.std().item<double>() << " joint " << joint << " 2nd-diff std "
              << a.std().item<double>() << " corr " << torch::corrcoef(c)[0][1].item<double>() << "\n";
  }
  return 0;
}

int eval(const std::string& ds_dir, const std::string& model_dir, bool noisy, int64_t max_windows, bool sample,
         bool train_split) {
  const auto d = dataset::load_dataset(ds_dir);
  if (model_dir == "mean") {  // the dataset's mean features for every window: the floor any model must beat
    CaptureEvalOptions o;
    o.max_windows = max_windows;
    o.setups = parse_setups("all");
    const auto mean = torch::from_blob(const_cast<float*>(d.mean.data()), {263}).clone();
    const auto stdv = torch::from_blob(const_cast<float*>(d.std.data()), {263}).clone();
    FeaturePredictor zero = [](const at::Tensor& imu, const at::Tensor&, const std::vector<int64_t>&) {
      return torch::zeros({imu.size(0), imu.size(1), 263});
    };
    const auto rep = evaluate_capture(zero, mean, stdv, 4, train_split ? d.train : d.val, d.fps, o, "mean features");
    std::cout << rep.to_markdown() << std::endl;
    return 0;
  }
  auto m = load_capture_model(model_dir);
  model::set_compute_threads(2);
  CaptureEvalOptions o;
  o.noisy = noisy;
  o.max_windows = max_windows;
  o.log_progress = true;
  o.decoding = sample ? CodeDecoding::kSample : CodeDecoding::kArgmax;
  const auto rep = evaluate_capture(*m, train_split ? d.train : d.val, d.fps, o);
  std::cout << rep.to_markdown() << "\n(" << rep.seconds << " s)\n";
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  std::vector<std::string> a(argv + 1, argv + argc);
  try {
    if (!a.empty() && a[0] == "profile")
      return profile(EGO4O_SOURCE_DIR, a.size() > 1 ? std::stoi(a[1]) : 2, a.size() > 2 ? a[2] : "");
    if (a.size() >= 2 && a[0] == "check") return check(a[1]);
    if (!a.empty() && a[0] == "speed") return speed(a.size() > 2 && a[1] == "--root" ? a[2] : EGO4O_SOURCE_DIR);
    if (a.size() >= 5 && a[0] == "train-encoder") {
      const auto d = dataset::load_dataset(a[1]);
      const auto vq = model::load_vqvae(a[2]);
      CaptureTrainOptions o;
      o.out_dir = a[4];
      o.resume = a.size() > 5 && a[5] == "resume";
      const auto r = train_encoder(load_encoder_config(a[3]), vq, d, o);
      return r.finished ? 0 : 3;
    }
    if (a.size() >= 4 && a[0] == "train-baseline") {
      const auto d = dataset::load_dataset(a[1]);
      CaptureTrainOptions o;
      o.out_dir = a[3];
      o.resume = a.size() > 4 && a[4] == "resume";
      const auto r = train_baseline(load_baseline_config(a[2]), d, o);
      return r.finished ? 0 : 3;
    }
    if (a.size() >= 3 && a[0] == "eval") {
      return eval(a[1], a[2], a.size() > 3 && a[3] == "noisy", a.size() > 4 ? std::stoll(a[4]) : 0,
                  a.size() > 5 && a[5] == "sample", a.size() > 6 && a[6] == "train");
    }
  } catch (const std::exception& e) {
    std::cerr << "error: " << e.what() << "\n";
    return 1;
  }
  std::cerr << "usage: see the comment at the top of pipeline/capture/tools/capture_bench.cpp\n";
  return 2;
}
