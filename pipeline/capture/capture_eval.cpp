// Capture evaluation per IMU setup (ego4o-code.md §5, conventions.md "Metrics"), VQ-VAE reconstruction, joint dumps.
#include "pipeline/capture/capture_eval.h"

#include <spdlog/spdlog.h>
#include <torch/torch.h>

#include <bit>
#include <chrono>
#include <filesystem>
#include <map>
#include <set>
#include <sstream>

#include "pipeline/capture/inputs.h"
#include "pipeline/core/metrics.h"
#include "pipeline/dataset/dataset.h"
#include "pipeline/model/recover.h"
#include "pipeline/model/vqvae.h"
#include "pipeline/model/vqvae_io.h"

namespace ego4o::capture {

namespace fs = std::filesystem;
using nlohmann::json;
using Clock = std::chrono::steady_clock;

PoseSummary summarise(const core::PoseMetrics& m, const std::string& name, int64_t windows) {
  PoseSummary s;
  s.name = name;
  s.windows = windows;
  s.frames = m.frames();
  s.mpjpe_mm = m.mpjpe_mm();
  s.pa_mpjpe_mm = m.pa_mpjpe_mm();
  s.global_mpjpe_mm = m.global_mpjpe_mm();
  s.jitter_km_s3 = m.jitter_km_s3();
  s.gt_jitter_km_s3 = m.gt_jitter_km_s3();
  s.root_drift_m_per_s = m.root_drift_m_per_s();
  return s;
}

json to_json(const PoseSummary& s) {
  json j = {{"name", s.name},
            {"windows", s.windows},
            {"frames", s.frames},
            {"mpjpe_mm", s.mpjpe_mm},
            {"pa_mpjpe_mm", s.pa_mpjpe_mm},
            {"global_mpjpe_mm", s.global_mpjpe_mm},
            {"jitter_km_s3", s.jitter_km_s3},
            {"gt_jitter_km_s3", s.gt_jitter_km_s3},
            {"root_drift_m_per_s", s.root_drift_m_per_s},
            {"feature_mse", s.feature_mse}};
  if (s.mask) j["mask"] = s.mask;
  return j;
}

namespace {

std::string row(const PoseSummary& s) {
  return fmt::format("| {} | {:.2f} | {:.2f} | {:.2f} | {:.3f} | {:.3f} | {:.3f} | {} |\n", s.name, s.mpjpe_mm,
                     s.pa_mpjpe_mm, s.global_mpjpe_mm, s.jitter_km_s3, s.gt_jitter_km_s3, s.root_drift_m_per_s,
                     s.windows);
}

const char* kTableHead =
    "| setup | MPJPE mm | PA-MPJPE mm | global mm | jitter km/s^3 | GT jitter km/s^3 | root drift m/s | windows |\n"
    "| --- | --- | --- | --- | --- | --- | --- | --- |\n";

core::JointSeq to_seq(const at::Tensor& j) {  // [T, 22, 3]
  const auto c = j.detach().to(torch::kDouble).contiguous();
  core::JointSeq s(static_cast<int>(c.size(0)), static_cast<int>(c.size(1)));
  const double* p = c.data_ptr<double>();
  for (size_t i = 0; i < s.p_m.size(); ++i) s.p_m[i] = core::Vec3(p[3 * i], p[3 * i + 1], p[3 * i + 2]);
  return s;
}

std::vector<int64_t> select_windows(int64_t n, int64_t max_windows) {
  std::vector<int64_t> w;
  if (max_windows <= 0 || max_windows >= n) {
    for (int64_t i = 0; i < n; ++i) w.push_back(i);
  } else {
    for (int64_t i = 0; i < max_windows; ++i) w.push_back(i * n / max_windows);
  }
  return w;
}

struct SplitViews {
  at::Tensor imu, features, joints;  // [N, T, ..], frames cut to the multiple
  int frames = 0;
};

SplitViews views(const dataset::Split& s, bool noisy, int multiple) {
  if (s.windows <= 0) throw std::invalid_argument("evaluate: the split has no windows");
  if (noisy && s.imu_noisy.empty())
    throw std::invalid_argument("evaluate: noisy inputs asked, the split has no imu_noisy");
  const int64_t n = s.windows, t = s.frames, tm = t - t % multiple;
  if (tm <= 0) throw std::invalid_argument("evaluate: windows shorter than one token step");
  const auto& imu = noisy ? s.imu_noisy : s.imu;
  if (static_cast<int64_t>(imu.size()) != n * t * 60 || static_cast<int64_t>(s.features.size()) != n * t * 263 ||
      static_cast<int64_t>(s.joints.size()) != n * t * 66) {
    throw std::invalid_argument("evaluate: split tensor sizes do not match windows x frames");
  }
  SplitViews v;
  v.frames = static_cast<int>(tm);
  v.imu = torch::from_blob(const_cast<float*>(imu.data()), {n, t, 5, 12}, torch::kFloat).narrow(1, 0, tm);
  v.features = torch::from_blob(const_cast<float*>(s.features.data()), {n, t, 263}, torch::kFloat).narrow(1, 0, tm);
  v.joints = torch::from_blob(const_cast<float*>(s.joints.data()), {n, t, 22, 3}, torch::kFloat).narrow(1, 0, tm);
  return v;
}

PoseSummary mean_of(const std::vector<const PoseSummary*>& items, const std::string& name) {
  PoseSummary m;
  m.name = name;
  if (items.empty()) return m;
  const double n = static_cast<double>(items.size());
  for (const auto* s : items) {
    m.windows += s->windows;
    m.frames += s->frames;
    m.mpjpe_mm += s->mpjpe_mm / n;
    m.pa_mpjpe_mm += s->pa_mpjpe_mm / n;
    m.global_mpjpe_mm += s->global_mpjpe_mm / n;
    m.jitter_km_s3 += s->jitter_km_s3 / n;
    m.gt_jitter_km_s3 += s->gt_jitter_km_s3 / n;
    m.root_drift_m_per_s += s->root_drift_m_per_s / n;
    m.feature_mse += s->feature_mse / n;
  }
  // Per setup, as in each entry: every setup sees the same windows and frames.
  m.windows = static_cast<int64_t>(static_cast<double>(m.windows) / n + 0.5);
  m.frames = static_cast<long>(static_cast<double>(m.frames) / n + 0.5);
  return m;
}

}  // namespace

json CaptureReport::to_json() const {
  json j = {{"model", model},   {"noisy", noisy},     {"fps", fps},       {"windows_per_setup", windows},
            {"frames", frames}, {"seconds", seconds}, {"mirror", mirror}, {"setups", json::object()}};
  // The layout: {"setups": {"H": {...}, ..., "all": {...}}, "mean": {...}} (mean over the 24).
  if (!decoding.empty()) j["decoding"] = decoding;
  if (code_temperature > 0) j["code_temperature"] = code_temperature;
  for (const auto& s : setups) j["setups"][s.name] = capture::to_json(s);
  if (mean_paper) j["mean"] = capture::to_json(*mean_paper);
  if (refine) {
    // With the mirror, every window-setup is refined twice (direct and mirrored): the cost counts both.
    j["refine"] = {{"config", refine->to_json()}, {"cost", refine_stats.to_json()}, {"branches", mirror ? 2 : 1}};
  }
  return j;
}

std::string CaptureReport::to_markdown() const {
  std::string out = fmt::format("{}: {} windows x {} frames at {} fps per setup, {} inputs\n\n", model, windows, frames,
                                fps, noisy ? "noisy" : "clean");
  out += kTableHead;
  for (const auto& s : setups) out += row(s);  // "all" (the five) is one of them
  if (mean_paper) out += row(*mean_paper);
  if (refine) {
    const double n = std::max<double>(1.0, static_cast<double>(refine_stats.windows));
    out += fmt::format(
        "\nrefinement: energy {:.4g} -> {:.4g} per window, {} evaluations, {:.0f} ms per window-setup{} ({:.1f} s)\n",
        refine_stats.energy_before / n, refine_stats.energy_after / n, refine_stats.evaluations,
        1000.0 * refine_stats.seconds / n, mirror ? " and branch (direct, mirror)" : "", refine_stats.seconds);
  }
  return out;
}

CaptureReport evaluate_capture(const FeaturePredictor& predict, const at::Tensor& mean_in, const at::Tensor& std_in,
                               int frames_multiple, const dataset::Split& split, double fps,
                               const CaptureEvalOptions& opt, const std::string& model_name) {
  if (opt.setups.empty()) throw std::invalid_argument("evaluate_capture: no setups");
  if (!(fps > 0)) throw std::invalid_argument("evaluate_capture: fps must be > 0");
  const auto t0 = Clock::now();
  torch::NoGradGuard ng;
  const SplitViews v = views(split, opt.noisy, std::max(1, frames_multiple));
  const auto mean = mean_in.to(torch::kFloat).reshape({263});
  const auto stdv = std_in.to(torch::kFloat).reshape({263});
  const auto windows = select_windows(split.windows, opt.max_windows);
  const int64_t batch = std::max<int64_t>(1, opt.batch);

  CaptureReport rep;
  rep.model = opt.mirror ? model_name + ", mirror-averaged" : model_name;
  rep.noisy = opt.noisy;
  rep.mirror = opt.mirror;
  rep.fps = fps;
  rep.windows = static_cast<int64_t>(windows.size());
  rep.frames = v.frames;
  if (!opt.dump_dir.empty()) fs::create_directories(opt.dump_dir);

  for (const auto& setup : opt.setups) {
    const auto ts = Clock::now();
    core::PoseMetrics metrics;
    double mse_sum = 0;
    std::optional<CaptureDumpWriter> dump;
    if (!opt.dump_dir.empty()) dump.emplace(opt.dump_dir, setup.name, setup.mask, fps, v.frames);
    for (size_t s = 0; s < windows.size(); s += static_cast<size_t>(batch)) {
      const size_t e = std::min(windows.size(), s + static_cast<size_t>(batch));
      const std::vector<int64_t> ids(windows.begin() + static_cast<long>(s), windows.begin() + static_cast<long>(e));
      const auto idx = torch::tensor(ids, torch::kLong);
      const auto imu = v.imu.index_select(0, idx);
      const auto active = mask_tensor(std::vector<core::ImuMask>(ids.size(), setup.mask));
      const auto gt_feat = model::normalise_features(v.features.index_select(0, idx), mean, stdv);
      auto predict_checked = [&](const at::Tensor& in, const at::Tensor& act) {
        auto pred = predict(in, act, ids).to(torch::kFloat);
        if (pred.sizes() != gt_feat.sizes()) {
          std::ostringstream m;
          m << "evaluate_capture: the prediction is " << pred.sizes() << ", expected " << gt_feat.sizes();
          throw std::runtime_error(m.str());
        }
        return pred;
      };
      auto joints_of = [&](const at::Tensor& pred) {
        return model::recover_from_ric(model::denormalise_features(pred, mean, stdv));
      };
      const auto pred = predict_checked(imu, active);
      mse_sum += torch::mse_loss(pred, gt_feat).item<double>() * static_cast<double>(ids.size());
      auto pj = joints_of(pred);
      if (opt.mirror) {
        const auto back = mirror_joint_positions(joints_of(predict_checked(mirror_imu(imu), mirror_active(active))));
        pj = 0.5 * (pj + restore_mirrored_bone_lengths(back));
      }
      const auto gj = v.joints.index_select(0, idx);
      for (size_t i = 0; i < ids.size(); ++i) {
        const auto p = pj[static_cast<int64_t>(i)], g = gj[static_cast<int64_t>(i)];
        metrics.add(to_seq(p), to_seq(g), fps);
        if (dump) dump->add(ids[i], g, p);
      }
    }
    if (dump) dump->close();
    auto sum = summarise(metrics, setup.name, rep.windows);
    sum.mask = setup.mask;
    sum.feature_mse = mse_sum / std::max<double>(1.0, static_cast<double>(windows.size()));
    if (opt.log_progress) {
      spdlog::info("eval {} {}: mpjpe {:.2f} mm, pa {:.2f} mm, jitter {:.3f} km/s^3 ({:.1f} s)", rep.model, setup.name,
                   sum.mpjpe_mm, sum.pa_mpjpe_mm, sum.jitter_km_s3,
                   std::chrono::duration<double>(Clock::now() - ts).count());
    }
    rep.setups.push_back(sum);
  }
  std::vector<const PoseSummary*> paper;
  for (const auto& s : rep.setups) {
    if (is_paper_setup(s.mask)) paper.push_back(&s);
    if (s.mask == core::kAllImus) rep.all_five = s;
  }
  if (!paper.empty()) {
    rep.mean_paper = mean_of(paper, paper.size() == paper_setups().size() ? std::string("mean-24")
                                                                          : fmt::format("mean-{}-of-24", paper.size()));
  }
  rep.seconds = std::chrono::duration<double>(Clock::now() - t0).count();
  return rep;
}

CaptureReport evaluate_capture(CaptureModel& model, const dataset::Split& split, double fps,
                               const CaptureEvalOptions& opt) {
  refine::RefineStats refine_stats;
  FeaturePredictor f = [&](const at::Tensor& imu, const at::Tensor& active, const std::vector<int64_t>&) {
    if (opt.refine) return predict_features_refined(model, imu, active, opt.decoding, fps, *opt.refine, &refine_stats);
    return predict_features(model, imu, active, opt.decoding);
  };
  if (opt.refine && model.kind != CaptureKind::kEncoder) {
    throw std::invalid_argument(
        "refinement needs an encoder model: it optimises the VQ-VAE latent, which a baseline has not");
  }
  if (model.kind == CaptureKind::kEncoder && split.frames / 4 > model.encoder_config.max_token_steps) {
    throw std::invalid_argument(fmt::format(
        "{}: the encoder takes at most {} token steps (max_token_steps in its config), the dataset's windows have "
        "{} ({} frames)",
        model.dir.empty() ? std::string("the model") : model.dir, model.encoder_config.max_token_steps,
        split.frames / 4, split.frames));
  }
  std::string name = to_string(model.kind);
  if (model.kind == CaptureKind::kEncoder && !model.encoder_config.name.empty())
    name += " " + model.encoder_config.name;
  if (model.kind == CaptureKind::kBaseline && !model.baseline_config.name.empty())
    name += " " + model.baseline_config.name;
  // The decoding moves the encoder's numbers by 10-20 mm (docs/RESULTS.md): always say which one.
  if (model.kind == CaptureKind::kEncoder) {
    const bool tempered = opt.decoding != CodeDecoding::kArgmax && model.code_temperature != 1.0;
    name += " (" + to_string(opt.decoding) + " codes" +
            (tempered ? fmt::format(", temperature {:g}", model.code_temperature) : std::string()) + ")";
  }
  if (opt.refine) {
    // The weights change the result as much as the iterations do: name each one that is not the default.
    const auto& r = *opt.refine;
    const refine::RefineConfig defaults;
    std::string weights;
    if (r.lambda_acc != defaults.lambda_acc) weights += fmt::format(", acceleration {:g}", r.lambda_acc);
    if (r.lambda_ori != defaults.lambda_ori) weights += fmt::format(", orientation {:g}", r.lambda_ori);
    if (r.lambda_facing > 0) weights += fmt::format(", facing {:g}", r.lambda_facing);
    if (r.lambda_smooth > 0) weights += fmt::format(", smoothness {:g}", r.lambda_smooth);
    name += fmt::format(", refined ({} L-BFGS iterations at most{})", r.max_iters, weights);
  }
  auto rep = evaluate_capture(f, model.mean, model.std, model.frames_multiple(), split, fps, opt, name);
  if (model.kind == CaptureKind::kEncoder) {
    rep.decoding = to_string(opt.decoding);
    if (opt.decoding != CodeDecoding::kArgmax) rep.code_temperature = model.code_temperature;  // argmax has none
  }
  if (opt.refine) {
    rep.refine = opt.refine;
    rep.refine_stats = refine_stats;
  }
  return rep;
}

json ReconReport::to_json() const {
  // The headline metrics at the top level (issue 4's layout), every metric under "overall", and one entry
  // per description keyed by its name.
  json j = {{"mpjpe_mm", overall.mpjpe_mm},
            {"pa_mpjpe_mm", overall.pa_mpjpe_mm},
            {"jitter_km_s3", overall.jitter_km_s3},
            {"fps", fps},
            {"windows", windows},
            {"frames", frames},
            {"seconds", seconds},
            {"latents", continuous_latents ? "continuous" : "codes"},
            {"overall", capture::to_json(overall)},
            {"codes_used", codes_used},
            {"per_description", json::object()}};
  for (const auto& d : per_description) j["per_description"][d.name] = capture::to_json(d);
  return j;
}

std::string ReconReport::to_markdown() const {
  std::string out = fmt::format("VQ-VAE reconstruction on {} windows x {} frames at {} fps{}\n\n", windows, frames, fps,
                                continuous_latents ? ", decoded from the continuous latents (quantiser bypassed)" : "");
  out +=
      "| description | MPJPE mm | PA-MPJPE mm | global mm | jitter km/s^3 | GT jitter km/s^3 | root drift m/s | "
      "windows |\n"
      "| --- | --- | --- | --- | --- | --- | --- | --- |\n";
  out += row(overall);
  for (const auto& d : per_description) out += row(d);
  out += "\ncodes used per part:";
  for (double u : codes_used) out += fmt::format(" {:.1f}%", 100.0 * u);
  out += "\n";
  return out;
}

ReconReport evaluate_reconstruction(model::VqvaeImpl& vqvae, const at::Tensor& mean_in, const at::Tensor& std_in,
                                    const dataset::Split& split, const std::vector<std::string>& descriptions,
                                    double fps, const ReconEvalOptions& opt) {
  if (!(fps > 0)) throw std::invalid_argument("evaluate_reconstruction: fps must be > 0");
  const auto t0 = Clock::now();
  torch::NoGradGuard ng;
  const bool was_training = vqvae.is_training();
  vqvae.eval();
  const SplitViews v = views(split, false, vqvae.frames_per_code());
  const auto mean = mean_in.to(torch::kFloat).reshape({263});
  const auto stdv = std_in.to(torch::kFloat).reshape({263});
  const auto windows = select_windows(split.windows, opt.max_windows);
  const int64_t batch = std::max<int64_t>(1, opt.batch);

  core::PoseMetrics all;
  std::map<int, core::PoseMetrics> per_desc;
  std::map<int, int64_t> per_desc_windows;
  std::map<int, double> per_desc_mse;
  std::vector<std::set<int64_t>> used(static_cast<size_t>(vqvae.num_parts()));
  double mse_sum = 0;
  std::optional<CaptureDumpWriter> dump;
  if (!opt.dump_dir.empty()) {
    fs::create_directories(opt.dump_dir);
    dump.emplace(opt.dump_dir, "recon", 0, fps, v.frames);
  }
  for (size_t s = 0; s < windows.size(); s += static_cast<size_t>(batch)) {
    const size_t e = std::min(windows.size(), s + static_cast<size_t>(batch));
    const std::vector<int64_t> ids(windows.begin() + static_cast<long>(s), windows.begin() + static_cast<long>(e));
    const auto idx = torch::tensor(ids, torch::kLong);
    const auto x = model::normalise_features(v.features.index_select(0, idx), mean, stdv);
    const auto codes = vqvae.encode(x);  // [B, P, T']
    const auto recon =
        opt.continuous_latents ? vqvae.decode_latents(vqvae.encode_latents(x)) : vqvae.decode_indices(codes);
    for (int p = 0; p < vqvae.num_parts(); ++p) {
      const auto c = codes.select(1, p).contiguous().to(torch::kLong);
      const int64_t* cp = c.data_ptr<int64_t>();
      used[static_cast<size_t>(p)].insert(cp, cp + c.numel());
    }
    const auto pj = model::recover_from_ric(model::denormalise_features(recon, mean, stdv));
    const auto gj = v.joints.index_select(0, idx);
    for (size_t i = 0; i < ids.size(); ++i) {
      const auto w = ids[i];
      const auto p = pj[static_cast<int64_t>(i)], g = gj[static_cast<int64_t>(i)];
      const auto ps = to_seq(p), gs = to_seq(g);
      const double mse = torch::mse_loss(recon[static_cast<int64_t>(i)], x[static_cast<int64_t>(i)]).item<double>();
      mse_sum += mse;
      all.add(ps, gs, fps);
      const int d = w < static_cast<int64_t>(split.description_id.size()) ? split.description_id[w] : -1;
      per_desc[d].add(ps, gs, fps);
      per_desc_windows[d] += 1;
      per_desc_mse[d] += mse;
      if (dump) dump->add(w, g, p);
    }
  }
  if (dump) dump->close();
  vqvae.train(was_training);

  ReconReport rep;
  rep.fps = fps;
  rep.continuous_latents = opt.continuous_latents;
  rep.windows = static_cast<int64_t>(windows.size());
  rep.frames = v.frames;
  rep.overall = summarise(all, "all windows", rep.windows);
  rep.overall.feature_mse = mse_sum / std::max<double>(1.0, static_cast<double>(windows.size()));
  // A label can name several descriptions (the same label with another text to the model: 83 labels for 103
  // descriptions in the shared data); as JSON keys they overwrote each other, so those get their id.
  auto label = [&](int d) {
    return d >= 0 && d < static_cast<int>(descriptions.size()) ? descriptions[d] : fmt::format("#{}", d);
  };
  std::map<std::string, int> label_uses;
  for (const auto& kv : per_desc) ++label_uses[label(kv.first)];
  for (const auto& [d, m] : per_desc) {
    const std::string name = label_uses[label(d)] > 1 ? fmt::format("{} #{}", label(d), d) : label(d);
    auto sum = summarise(m, name, per_desc_windows[d]);
    sum.feature_mse = per_desc_mse[d] / static_cast<double>(per_desc_windows[d]);
    rep.per_description.push_back(sum);
  }
  for (const auto& u : used) rep.codes_used.push_back(static_cast<double>(u.size()) / vqvae.codebook_size());
  rep.seconds = std::chrono::duration<double>(Clock::now() - t0).count();
  return rep;
}

// ---- dumps ----

CaptureDumpWriter::CaptureDumpWriter(const std::string& dir, const std::string& name, core::ImuMask mask, double fps,
                                     int frames)
    : dir_(dir), name_(name), mask_(mask), fps_(fps), frames_(frames) {
  fs::create_directories(dir_);
  fs::remove(fs::path(dir_) / (name_ + ".json"));
  const auto file = (fs::path(dir_) / (name_ + ".f32")).string();
  data_.open(file, std::ios::binary | std::ios::trunc);
  if (!data_) throw std::runtime_error(file + ": cannot be written");
}

CaptureDumpWriter::~CaptureDumpWriter() {
  try {
    close();
  } catch (const std::exception& e) {
    spdlog::error("joint dump {}: {}", name_, e.what());
  }
}

void CaptureDumpWriter::add(int64_t window_id, const at::Tensor& gt, const at::Tensor& pred) {
  if (closed_) throw std::logic_error("CaptureDumpWriter: add after close");
  for (const auto* t : {&gt, &pred}) {
    if (t->dim() != 3 || t->size(0) != frames_ || t->size(1) != 22 || t->size(2) != 3) {
      std::ostringstream s;
      s << "CaptureDumpWriter: expected [" << frames_ << ", 22, 3], got " << t->sizes();
      throw std::invalid_argument(s.str());
    }
    const auto c = t->detach().to(torch::kCPU, torch::kFloat).contiguous();
    static_assert(std::endian::native == std::endian::little, "dumps are written little-endian as in memory");
    data_.write(reinterpret_cast<const char*>(c.data_ptr<float>()), static_cast<std::streamsize>(c.numel() * 4));
  }
  if (!data_) throw std::runtime_error(dir_ + "/" + name_ + ".f32: write failed");
  ids_.push_back(window_id);
}

void CaptureDumpWriter::close() {
  if (closed_) return;
  closed_ = true;
  data_.close();
  const json h = {{"format", "ego4o-joint-dump"},
                  {"version", 1},
                  {"name", name_},
                  {"mask", mask_},
                  {"fps", fps_},
                  {"windows", ids_.size()},
                  {"frames", frames_},
                  {"joints", 22},
                  {"window_ids", ids_},
                  {"data", name_ + ".f32"},
                  {"layout",
                   "float32 little-endian, C order [windows][2][frames][22][3]; [i][0] ground truth, "
                   "[i][1] prediction"},
                  {"units", "m"},
                  {"frame", "the dataset's aligned global frame (Y up)"}};
  const auto file = (fs::path(dir_) / (name_ + ".json")).string();
  std::ofstream f(file);
  f << h.dump(2) << "\n";
  if (!f) throw std::runtime_error(file + ": write failed");
}

JointDump read_joint_dump(const std::string& json_file) {
  std::ifstream f(json_file);
  if (!f) throw std::runtime_error(json_file + ": cannot open");
  JointDump d;
  try {
    d.header = json::parse(f);
  } catch (const json::exception& e) {
    throw std::runtime_error(json_file + ": not valid JSON: " + e.what());
  }
  if (d.header.value("format", "") != "ego4o-joint-dump") throw std::runtime_error(json_file + ": not a joint dump");
  const int64_t n = d.header.at("windows").get<int64_t>(), t = d.header.at("frames").get<int64_t>(),
                j = d.header.at("joints").get<int64_t>();
  const auto data_file = (fs::path(json_file).parent_path() / d.header.at("data").get<std::string>()).string();
  std::ifstream in(data_file, std::ios::binary | std::ios::ate);
  if (!in) throw std::runtime_error(data_file + ": cannot open");
  const int64_t bytes = static_cast<int64_t>(in.tellg());
  if (bytes != n * 2 * t * j * 3 * 4) {
    throw std::runtime_error(data_file + ": " + std::to_string(bytes) + " bytes, the header says " +
                             std::to_string(n * 2 * t * j * 3 * 4));
  }
  d.data = torch::empty({n, 2, t, j, 3}, torch::kFloat);
  in.seekg(0);
  in.read(reinterpret_cast<char*>(d.data.data_ptr<float>()), bytes);
  if (!in) throw std::runtime_error(data_file + ": short read");
  return d;
}

}  // namespace ego4o::capture
