// Capture evaluation per setup (oracle = 0 mm), joint dumps, and the VQ-VAE reconstruction evaluation.
// libtorch first: its glog defines CHECK, and Catch's CHECK must be the one that stays defined.
#include <torch/torch.h>
#include <catch2/catch.hpp>

#include <sys/wait.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>

#include "pipeline/capture/capture_eval.h"
#include "pipeline/capture/capture_model.h"
#include "pipeline/capture/inputs.h"
#include "test_encoder_support.h"
#include "test_support.h"

using namespace ego4o;
using namespace ego4o::capture;
namespace fs = std::filesystem;

namespace {

// Returns the split's GT features (normalised = raw here: mean 0, std 1), optionally shifted in root height.
FeaturePredictor oracle(const dataset::Split& s, float lift_m = 0.f) {
  return [&s, lift_m](const at::Tensor&, const at::Tensor& active, const std::vector<int64_t>& ids) {
    REQUIRE(active.size(0) == static_cast<int64_t>(ids.size()));
    auto all = test::features_of(s);
    auto f = all.index_select(0, torch::tensor(ids, torch::kLong));
    // Root height and every ric y (absolute heights in HumanML3D): the whole body moves up, nothing root-relative
    // changes.
    f.select(2, 3).add_(lift_m);
    for (int j = 1; j < 22; ++j) f.select(2, 5 + 3 * (j - 1)).add_(lift_m);
    return f;
  };
}

// Runs examples/python/score_dump.py with `args`, its output in dir/py.out and dir/py.err; returns its exit code
// (-1 when it did not exit).
int run_scorer(const fs::path& dir, const std::string& args) {
  const std::string cmd = "/usr/bin/python3 examples/python/score_dump.py " + args + " >" + (dir / "py.out").string() +
                          " 2>" + (dir / "py.err").string();
  const int status = std::system(cmd.c_str());
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

}  // namespace

TEST_CASE("evaluation of a prediction equal to the ground truth gives 0 mm", "[eval]") {
  const auto ds = test::synthetic_dataset(2, 6, 16);
  const auto mean = torch::zeros({263}), stdv = torch::ones({263});
  CaptureEvalOptions opt;
  const auto rep = evaluate_capture(oracle(ds.val), mean, stdv, 4, ds.val, 30.0, opt, "oracle");
  REQUIRE(rep.setups.size() == 25);
  CHECK(rep.windows == 6);
  CHECK(rep.frames == 16);
  for (const auto& s : rep.setups) {
    CHECK(s.mpjpe_mm < 1e-3);
    CHECK(s.pa_mpjpe_mm < 1e-3);
    CHECK(s.global_mpjpe_mm < 1e-3);
    CHECK(s.feature_mse < 1e-12);
    CHECK(s.frames == 6 * 16);
    CHECK(s.jitter_km_s3 == Approx(s.gt_jitter_km_s3));
    CHECK(s.jitter_km_s3 > 0);
  }
  REQUIRE(rep.mean_paper);
  CHECK(rep.mean_paper->name == "mean-24");
  CHECK(rep.mean_paper->mpjpe_mm < 1e-3);
  CHECK(rep.mean_paper->frames == 6 * 16);  // per setup, as in each entry (it summed the 24)
  CHECK(rep.mean_paper->windows == 6);
  REQUIRE(rep.all_five);
  CHECK(rep.all_five->name == "all");
  CHECK(rep.to_markdown().find("| mean-24 |") != std::string::npos);
  const auto j = rep.to_json();
  CHECK(j["setups"].size() == 25);
  CHECK(j["setups"].contains("H"));
  CHECK(j["setups"]["all"]["mpjpe_mm"].get<double>() < 1e-3);
  CHECK(j["mean"]["name"] == "mean-24");

  // A prediction lifted by 5 cm: the root-relative metrics stay 0, the global error is 50 mm.
  CaptureEvalOptions two;
  two.setups = parse_setups("H,LW+RW");
  const auto lifted = evaluate_capture(oracle(ds.val, 0.05f), mean, stdv, 4, ds.val, 30.0, two, "lifted");
  REQUIRE(lifted.setups.size() == 2);
  CHECK_FALSE(lifted.all_five);
  REQUIRE(lifted.mean_paper);
  CHECK(lifted.mean_paper->name == "mean-2-of-24");
  CHECK(lifted.setups[0].mpjpe_mm < 1e-3);
  CHECK(lifted.setups[0].global_mpjpe_mm == Approx(50.0).epsilon(1e-4));
}

TEST_CASE("evaluation options: window subsets, noisy inputs, shapes", "[eval]") {
  const auto ds = test::synthetic_dataset(2, 10, 16, /*noisy=*/false);
  const auto mean = torch::zeros({263}), stdv = torch::ones({263});
  CaptureEvalOptions opt;
  opt.setups = parse_setups("all");
  opt.max_windows = 3;
  opt.batch = 2;
  const auto rep = evaluate_capture(oracle(ds.val), mean, stdv, 4, ds.val, 30.0, opt);
  CHECK(rep.windows == 3);
  CHECK(rep.setups[0].frames == 3 * 16);
  opt.noisy = true;
  CHECK_THROWS_WITH(evaluate_capture(oracle(ds.val), mean, stdv, 4, ds.val, 30.0, opt), Catch::Contains("imu_noisy"));
  opt.noisy = false;
  FeaturePredictor bad = [](const at::Tensor& imu, const at::Tensor&, const std::vector<int64_t>&) {
    return torch::zeros({imu.size(0), 12, 263});
  };
  CHECK_THROWS_WITH(evaluate_capture(bad, mean, stdv, 4, ds.val, 30.0, opt), Catch::Contains("prediction"));
}

TEST_CASE("joint dumps hold GT and prediction per window, little-endian float32", "[eval]") {
  const auto ds = test::synthetic_dataset(2, 4, 16);
  const auto mean = torch::zeros({263}), stdv = torch::ones({263});
  const auto dir = test::temp_dir("encoder_dump");
  CaptureEvalOptions opt;
  opt.setups = parse_setups("LW+RW,all");
  opt.dump_dir = dir.string();
  opt.batch = 3;
  evaluate_capture(oracle(ds.val, 0.1f), mean, stdv, 4, ds.val, 30.0, opt);
  REQUIRE(fs::exists(dir / "LW+RW.json"));
  REQUIRE(fs::exists(dir / "all.f32"));
  const auto d = read_joint_dump((dir / "LW+RW.json").string());
  CHECK(d.header["name"] == "LW+RW");
  CHECK(d.header["mask"] == 0x6);
  CHECK(d.header["fps"] == 30.0);
  CHECK(d.header["units"] == "m");  // as documented (docs/TRAINING.md); the frame in its own field
  CHECK(d.header["window_ids"] == nlohmann::json({0, 1, 2, 3}));
  REQUIRE(d.data.sizes() == at::IntArrayRef({4, 2, 16, 22, 3}));
  const auto gt = torch::from_blob(const_cast<float*>(ds.val.joints.data()), {4, 16, 22, 3}, torch::kFloat);
  CHECK(torch::equal(d.data.select(1, 0), gt));
  const auto diff = d.data.select(1, 1) - d.data.select(1, 0);  // the 10 cm lift in y only
  CHECK(diff.select(-1, 1).sub(0.1f).abs().max().item<float>() < 1e-5f);
  CHECK(diff.select(-1, 0).abs().max().item<float>() < 1e-5f);
}

TEST_CASE("mirror averaging asks about each window's mirror and averages its joints, mirrored back", "[eval]") {
  const auto ds = test::synthetic_dataset(2, 3, 16);
  const auto mean = torch::zeros({263}), stdv = torch::ones({263});
  const auto dir = test::temp_dir("encoder_mirror");
  std::vector<at::Tensor> imus, actives;
  // The ground truth when asked about the window, the truth lifted by 10 cm when asked about its mirror: the
  // average is the truth's with its mirror image, lifted by 5 cm, and the feature error is the direct one's.
  const auto truth = oracle(ds.val), lifted = oracle(ds.val, 0.1f);
  FeaturePredictor recording = [&](const at::Tensor& imu, const at::Tensor& active, const std::vector<int64_t>& ids) {
    imus.push_back(imu.clone());
    actives.push_back(active.clone());
    return imus.size() == 1 ? truth(imu, active, ids) : lifted(imu, active, ids);
  };
  CaptureEvalOptions opt;
  opt.setups = parse_setups("LW+LP+H");
  opt.dump_dir = dir.string();
  opt.mirror = true;
  const auto rep = evaluate_capture(recording, mean, stdv, 4, ds.val, 30.0, opt, "truth");
  REQUIRE(imus.size() == 2);  // one batch: the window, then its mirror
  CHECK(torch::equal(imus[1], mirror_imu(imus[0])));
  CHECK(torch::equal(actives[1], mask_tensor(std::vector<core::ImuMask>(3, parse_setups("RW+RP+H")[0].mask))));
  CHECK(rep.mirror);
  CHECK(rep.model == "truth, mirror-averaged");
  CHECK(rep.to_json()["mirror"] == true);
  CHECK(rep.setups[0].feature_mse < 1e-12);  // the direct prediction's

  const auto d = read_joint_dump((dir / "LW+LP+H.json").string());
  const auto gt = d.data.select(1, 0);
  const auto expected =
      0.5 * (gt + restore_mirrored_bone_lengths(mirror_joint_positions(gt))) + torch::tensor({0.f, 0.05f, 0.f});
  CHECK(torch::allclose(d.data.select(1, 1), expected, 1e-5, 1e-5));
  CHECK(rep.setups[0].mpjpe_mm > 1.0);  // the synthetic bodies are not symmetric
}

TEST_CASE("the example scorer (numpy) reproduces the C++ metrics from a joint dump", "[eval]") {
  const auto ds = test::synthetic_dataset(2, 5, 16);
  const auto mean = torch::zeros({263}), stdv = torch::ones({263});
  // The ground truth with a fixed ripple on every feature: rotations, velocities and positions all go wrong,
  // so each metric has something to measure.
  const auto exact = oracle(ds.val);
  FeaturePredictor rippled = [&exact](const at::Tensor& imu, const at::Tensor& active,
                                      const std::vector<int64_t>& ids) {
    auto f = exact(imu, active, ids);
    return f + 0.05f * torch::sin(0.37f * torch::arange(f.numel(), torch::kFloat).reshape(f.sizes()));
  };
  const auto dir = test::temp_dir("encoder_dump_scorer");
  CaptureEvalOptions opt;
  opt.setups = parse_setups("H,all");
  opt.dump_dir = dir.string();
  const auto rep = evaluate_capture(rippled, mean, stdv, 4, ds.val, 30.0, opt);
  REQUIRE(rep.setups.size() == 2);

  std::ofstream(dir / "windows.json") << R"({"subject": ["a", "b", "a", "b", "a"]})";
  const int rc = run_scorer(dir, (dir / "H.json").string() + " " + (dir / "all.json").string() + " --json " +
                                     (dir / "scores.json").string() + " --windows " + (dir / "windows.json").string());
  INFO("python stderr: " << test::read_text(dir / "py.err"));
  REQUIRE(rc == 0);
  const auto scores = nlohmann::json::parse(test::read_text(dir / "scores.json"));
  for (const auto& s : rep.setups) {
    INFO("setup " << s.name);
    const auto& p = scores.at(s.name);
    CHECK(s.mpjpe_mm > 1.0);
    CHECK(p.at("windows").get<int>() == 5);
    CHECK(p.at("mpjpe_mm").get<double>() == Approx(s.mpjpe_mm).epsilon(1e-4));
    CHECK(p.at("pa_mpjpe_mm").get<double>() == Approx(s.pa_mpjpe_mm).epsilon(1e-4));
    CHECK(p.at("global_mpjpe_mm").get<double>() == Approx(s.global_mpjpe_mm).epsilon(1e-4));
    CHECK(p.at("jitter_km_s3").get<double>() == Approx(s.jitter_km_s3).epsilon(1e-4));
    CHECK(p.at("gt_jitter_km_s3").get<double>() == Approx(s.gt_jitter_km_s3).epsilon(1e-4));
    // Per subject: windows of equal length, so the window-weighted mean of the subjects is the whole.
    const auto& a = p.at("per_subject").at("a");
    const auto& b = p.at("per_subject").at("b");
    CHECK(a.at("windows").get<int>() == 3);
    CHECK(b.at("windows").get<int>() == 2);
    CHECK((3 * a.at("mpjpe_mm").get<double>() + 2 * b.at("mpjpe_mm").get<double>()) / 5 ==
          Approx(s.mpjpe_mm).epsilon(1e-4));
  }

  // A prediction turned about the vertical from frame 1 on (feature 0 of row 0 is half the yaw step): the
  // scorer's yaw-aligned MPJPE takes the turn out, and it reports the turn.
  FeaturePredictor turned = [&exact](const at::Tensor& imu, const at::Tensor& active, const std::vector<int64_t>& ids) {
    auto f = exact(imu, active, ids);
    f.select(1, 0).select(1, 0).add_(0.1f);
    return f;
  };
  const auto turned_dir = test::temp_dir("encoder_dump_scorer_turned");
  CaptureEvalOptions one;
  one.setups = parse_setups("H");
  one.dump_dir = turned_dir.string();
  const auto tr = evaluate_capture(turned, mean, stdv, 4, ds.val, 30.0, one);
  REQUIRE(run_scorer(turned_dir,
                     (turned_dir / "H.json").string() + " --json " + (turned_dir / "scores.json").string()) == 0);
  const auto ts = nlohmann::json::parse(test::read_text(turned_dir / "scores.json")).at("H");
  CHECK(tr.setups[0].mpjpe_mm > 10.0);
  CHECK(ts.at("mpjpe_mm").get<double>() == Approx(tr.setups[0].mpjpe_mm).epsilon(1e-4));
  CHECK(ts.at("yaw_aligned_mpjpe_mm").get<double>() < 1e-2);
  CHECK(ts.at("mean_abs_yaw_error_deg").get<double>() == Approx(0.2 * 180.0 / M_PI * 15.0 / 16.0).epsilon(1e-3));

  // A data file shorter than its header says is refused by name, with exit code 1.
  fs::resize_file(dir / "H.f32", fs::file_size(dir / "H.f32") - 4);
  CHECK(run_scorer(dir, (dir / "H.json").string()) == 1);
  CHECK_THAT(test::read_text(dir / "py.err"), Catch::Contains("H.f32") && Catch::Contains("the header says"));
}

TEST_CASE("a capture model evaluates through the same path, argmax, sampled or expected codes", "[eval]") {
  const auto ds = test::synthetic_dataset(4, 3, 16);
  auto vq = test::tiny_vqvae(test::features_of(ds.train));
  auto m = test::tiny_encoder_model(vq);
  CaptureEvalOptions opt;
  opt.setups = parse_setups("H,all");
  const auto a = evaluate_capture(m, ds.val, 30.0, opt);
  CHECK(a.setups.size() == 2);
  CHECK(a.model.find("encoder") == 0);
  CHECK(a.model.find("(argmax codes)") != std::string::npos);  // the default is named too
  CHECK(a.to_json()["decoding"] == "argmax");
  CHECK(std::isfinite(a.setups[0].mpjpe_mm));
  CHECK(a.setups[0].mpjpe_mm > 0);
  const auto again = evaluate_capture(m, ds.val, 30.0, opt);
  CHECK(again.setups[0].mpjpe_mm == a.setups[0].mpjpe_mm);  // argmax: bit for bit
  opt.decoding = CodeDecoding::kSample;
  const auto s = evaluate_capture(m, ds.val, 30.0, opt);
  CHECK(s.model.find("(sample codes)") != std::string::npos);
  CHECK(std::isfinite(s.setups[1].mpjpe_mm));
  opt.decoding = CodeDecoding::kExpected;
  const auto e = evaluate_capture(m, ds.val, 30.0, opt);
  CHECK(e.model.find("(expected codes)") != std::string::npos);
  CHECK(e.to_json()["decoding"] == "expected");
  CHECK(std::isfinite(e.setups[0].mpjpe_mm));
  CHECK(e.setups[0].mpjpe_mm != a.setups[0].mpjpe_mm);  // a mixture of codes, not the argmax one
  CHECK(parse_code_decoding("expected") == CodeDecoding::kExpected);
  CHECK_THROWS_AS(parse_code_decoding("mean"), std::invalid_argument);
  // Windows longer than the encoder's positions: refused up front, naming the config key.
  m.encoder_config.max_token_steps = ds.val.frames / 4 - 1;
  CHECK_THROWS_WITH(evaluate_capture(m, ds.val, 30.0, opt),
                    Catch::Contains("max_token_steps") && Catch::Contains(std::to_string(ds.val.frames) + " frames"));
}

TEST_CASE("the code temperature divides the logits before expected and sampled decoding, not argmax", "[eval]") {
  const auto ds = test::synthetic_dataset(4, 3, 16);
  auto vq = test::tiny_vqvae(test::features_of(ds.train));
  const auto& v = *vq.model;
  torch::manual_seed(3);
  const auto logits = 4.0 * torch::randn({2, 6, 3, 16});
  for (const double t : {0.5, 1.5, 3.0}) {
    CHECK(torch::allclose(latents_from_logits(v, logits, CodeDecoding::kExpected, t),
                          codes_to_latents(torch::softmax(logits / t, -1), v), 1e-5, 1e-6));
    CHECK(torch::equal(latents_from_logits(v, logits, CodeDecoding::kArgmax, t),
                       latents_from_logits(v, logits, CodeDecoding::kArgmax)));
  }
  // Hot: every code weighs the same, the latent is each part's codebook mean. Cold: the argmax code.
  CHECK(torch::allclose(latents_from_logits(v, logits, CodeDecoding::kExpected, 1e6),
                        codes_to_latents(torch::full({2, 6, 3, 16}, 1.0 / 16), v), 1e-4, 1e-5));
  CHECK(torch::allclose(latents_from_logits(v, logits, CodeDecoding::kExpected, 1e-4),
                        latents_from_logits(v, logits, CodeDecoding::kArgmax), 1e-4, 1e-5));
  torch::manual_seed(9);
  const auto cold = latents_from_logits(v, logits, CodeDecoding::kSample, 1e-6);  // sampling at T -> 0 is argmax
  CHECK(torch::equal(cold, latents_from_logits(v, logits, CodeDecoding::kArgmax)));
  CHECK_THROWS_AS(latents_from_logits(v, logits, CodeDecoding::kExpected, 0.0), std::invalid_argument);

  // The model's temperature reaches every prediction and the report says which it was.
  auto m = test::tiny_encoder_model(vq);
  CHECK(m.code_temperature == 1.0);
  CaptureEvalOptions opt;
  opt.setups = parse_setups("LW+RW");
  opt.decoding = CodeDecoding::kExpected;
  const auto plain = evaluate_capture(m, ds.val, 30.0, opt);
  CHECK(plain.model.find("(expected codes)") != std::string::npos);
  CHECK(plain.to_json()["code_temperature"] == 1.0);
  m.code_temperature = 2.0;
  const auto hot = evaluate_capture(m, ds.val, 30.0, opt);
  CHECK(hot.model.find("(expected codes, temperature 2)") != std::string::npos);
  CHECK(hot.to_json()["code_temperature"] == 2.0);
  CHECK(hot.setups[0].mpjpe_mm != plain.setups[0].mpjpe_mm);
  opt.decoding = CodeDecoding::kArgmax;
  const auto arg = evaluate_capture(m, ds.val, 30.0, opt);
  CHECK(arg.model.find("temperature") == std::string::npos);
  CHECK_FALSE(arg.to_json().contains("code_temperature"));  // argmax does not depend on it
}

TEST_CASE("the shipped model loads with its calibrated code temperature", "[eval]") {
  const auto m = load_capture_model(std::string(EGO4O_SOURCE_DIR) + "/models/default");
  REQUIRE(m->kind == CaptureKind::kEncoder);
  CHECK(m->code_temperature == 1.25);  // docs/RESULTS.md "Code temperature"; the daemon decodes with it
  CHECK(m->encoder_config.code_temperature == 1.25);
  const auto f = predict_features(*m, torch::zeros({1, 16, 5, 12}), torch::ones({1, 5}), CodeDecoding::kExpected);
  CHECK(f.sizes() == at::IntArrayRef({1, 16, 263}));
  CHECK(torch::isfinite(f).all().item<bool>());
}

TEST_CASE("VQ-VAE reconstruction evaluation: overall and per description", "[eval]") {
  const auto ds = test::synthetic_dataset(4, 6, 16);
  auto vq = test::tiny_vqvae(test::features_of(ds.train));
  ReconEvalOptions opt;
  opt.batch = 4;
  opt.dump_dir = test::temp_dir("encoder_recon_dump").string();
  const auto rep = evaluate_reconstruction(*vq.model, vq.mean, vq.std, ds.val, ds.descriptions, 30.0, opt);
  CHECK(rep.windows == 6);
  CHECK(rep.overall.frames == 6 * 16);
  CHECK(rep.overall.mpjpe_mm > 0);
  REQUIRE(rep.per_description.size() == 2);
  CHECK(rep.per_description[0].name == "walking");
  CHECK(rep.per_description[1].name == "waving");
  CHECK(rep.per_description[0].windows + rep.per_description[1].windows == 6);
  REQUIRE(rep.codes_used.size() == 6);
  for (double u : rep.codes_used) {
    CHECK(u > 0);
    CHECK(u <= 1);
  }
  CHECK(rep.to_markdown().find("walking") != std::string::npos);
  CHECK(fs::exists(fs::path(opt.dump_dir) / "recon.json"));
  // The reconstruction of the VQ-VAE itself is what the recon path decodes: check against reconstruct().
  const auto x = test::features_of(ds.val);
  const auto r = model::reconstruct(*vq.model, x);
  const auto mse = torch::mse_loss(r, x).item<double>();
  CHECK(rep.overall.feature_mse == Approx(mse).epsilon(1e-3));

  // The JSON layout of issue 4: headline metrics at the top, descriptions keyed by name.
  const auto j = rep.to_json();
  CHECK(j.at("mpjpe_mm").get<double>() == rep.overall.mpjpe_mm);
  CHECK(j.at("pa_mpjpe_mm").get<double>() == rep.overall.pa_mpjpe_mm);
  CHECK(j.at("jitter_km_s3").get<double>() == rep.overall.jitter_km_s3);
  CHECK(j.at("latents") == "codes");
  CHECK(j.at("per_description").at("waving").at("windows") == rep.per_description[1].windows);
  {
    // Two descriptions with one label (another text to the model) stay apart in the JSON: "label #id".
    auto same = ds.descriptions;
    same[1] = same[0];
    const auto r2 = evaluate_reconstruction(*vq.model, vq.mean, vq.std, ds.val, same, 30.0, ReconEvalOptions{});
    const auto j2 = r2.to_json().at("per_description");
    REQUIRE(j2.size() == 2);
    CHECK(j2.at(same[0] + " #0").at("windows") == rep.per_description[0].windows);
    CHECK(j2.at(same[0] + " #1").at("windows") == rep.per_description[1].windows);
  }

  // The quantiser-bypass diagnostic decodes the continuous latents.
  ReconEvalOptions bypass;
  bypass.batch = 4;
  bypass.continuous_latents = true;
  const auto rc = evaluate_reconstruction(*vq.model, vq.mean, vq.std, ds.val, ds.descriptions, 30.0, bypass);
  torch::NoGradGuard ng;
  const auto rl = vq.model->decode_latents(vq.model->encode_latents(x));
  CHECK(rc.overall.feature_mse == Approx(torch::mse_loss(rl, x).item<double>()).epsilon(1e-3));
  CHECK(rc.overall.feature_mse != rep.overall.feature_mse);
  CHECK(rc.to_json().at("latents") == "continuous");
}
