// The trainers' shared pieces: the epoch sampler resumes exactly, the checkpoint restores weights, Adam
// and the generator, and refuses a checkpoint of another kind or architecture, naming its file.
// libtorch first: its glog defines CHECK, and Catch's CHECK must be the one that stays defined.
#include <torch/torch.h>
// clang-format off
#include <catch2/catch.hpp>
// clang-format on

#include <filesystem>
#include <fstream>
#include <limits>
#include <set>

#include "pipeline/model/train_support.h"
#include "test_support.h"

using namespace ego4o;
using namespace ego4o::model;
namespace fs = std::filesystem;

TEST_CASE("the window sampler covers each window once per epoch and resumes mid-epoch", "[train]") {
  WindowSampler a(10, 3, 42);
  std::set<int64_t> seen;
  for (int b = 0; b < 3; ++b) {
    for (const int64_t i : a.next()) seen.insert(i);
  }
  CHECK(seen.size() == 9);  // 3 batches of 3 from one shuffle; the 10th window waits for the partial batch
  CHECK(a.epoch() == 0);
  a.next();  // a fourth batch would run past the end: a fresh shuffle
  CHECK(a.epoch() == 1);

  const auto state = a.state();
  WindowSampler b(10, 3, 7);  // another seed: restore must overwrite everything
  b.restore(state);
  for (int i = 0; i < 20; ++i) CHECK(a.next() == b.next());
  CHECK(a.epoch() == b.epoch());

  WindowSampler other(11, 3, 42);
  CHECK_THROWS_WITH(other.restore(state), Catch::Contains("10 windows"));
  CHECK_THROWS(WindowSampler(4, 5, 1));
}

TEST_CASE("a checkpoint restores weights, Adam and the generator, and checks what must match", "[train]") {
  torch::manual_seed(3);
  torch::nn::Linear net(4, 2);
  torch::optim::Adam adam(net->parameters(), torch::optim::AdamOptions(1e-2));
  auto step = [&](torch::nn::Linear& m, torch::optim::Adam& opt) {
    const auto x = torch::randn({8, 4});
    const auto loss = m->forward(x).pow(2).mean();
    opt.zero_grad();
    loss.backward();
    opt.step();
  };
  for (int i = 0; i < 3; ++i) step(net, adam);

  const fs::path dir = test::temp_dir("train_support_ckpt") / "checkpoint";
  const TrainCheckpoint ckpt{dir};
  CHECK_FALSE(ckpt.exists());
  const nlohmann::json arch = {{"width", 4}};
  ckpt.save(*net, adam, {{"step", 3}, {"kind", "toy"}, {"architecture", arch}});
  CHECK(ckpt.exists());
  CHECK_FALSE(fs::exists(dir.string() + ".tmp"));
  CHECK(ckpt.step() == 3);
  {  // Weights that went NaN are not saved over it: the checkpoint of step 3 stays.
    torch::NoGradGuard ng;
    const auto good = net->weight.clone();
    net->weight[0][0].fill_(std::numeric_limits<float>::quiet_NaN());
    CHECK_THROWS_WITH(ckpt.save(*net, adam, {{"step", 4}}), Catch::Contains("weight is not finite"));
    net->weight.copy_(good);
  }
  CHECK(ckpt.step() == 3);

  // The uninterrupted run takes two more steps...
  step(net, adam);
  step(net, adam);

  // ...and a fresh module restored from the checkpoint takes the same two.
  torch::manual_seed(99);
  torch::nn::Linear again(4, 2);
  torch::optim::Adam adam2(again->parameters(), torch::optim::AdamOptions(1e-2));
  const auto st = ckpt.load(*again, adam2, {{"kind", "toy"}, {"architecture", arch}});
  CHECK(st.at("step").get<int>() == 3);
  step(again, adam2);
  step(again, adam2);
  CHECK(torch::equal(again->weight, net->weight));
  CHECK(torch::equal(again->bias, net->bias));

  torch::nn::Linear third(4, 2);
  torch::optim::Adam adam3(third->parameters(), torch::optim::AdamOptions(1e-2));
  CHECK_THROWS_WITH(ckpt.load(*third, adam3, {{"architecture", {{"width", 8}}}}),
                    Catch::Contains("state.json") && Catch::Contains("architecture"));
  CHECK_THROWS_WITH(ckpt.load(*third, adam3, {{"kind", "other"}}), Catch::Contains("kind"));

  // A second save swaps through checkpoint.old and leaves neither it nor the .tmp behind; remove() clears all.
  ckpt.save(*net, adam, {{"step", 5}, {"kind", "toy"}, {"architecture", arch}});
  CHECK(ckpt.step() == 5);
  CHECK_FALSE(fs::exists(dir.string() + ".old"));
  CHECK_FALSE(fs::exists(dir.string() + ".tmp"));

  std::ofstream(dir / "state.json") << "{ not json";
  CHECK_THROWS_WITH(ckpt.load(*third, adam3, nlohmann::json::object()), Catch::Contains("unreadable checkpoint state"));
  ckpt.remove();
  CHECK_FALSE(ckpt.exists());
  CHECK_FALSE(fs::exists(dir));
}

TEST_CASE("resolve_resume refuses what would lose a run", "[train]") {
  const fs::path out = test::temp_dir("train_support_resume");
  const TrainCheckpoint ckpt{out / "checkpoint"};
  CHECK_FALSE(resolve_resume(out, ckpt, false));
  CHECK_FALSE(resolve_resume(out, ckpt, true));  // nothing there: a fresh start
  std::ofstream(out / "model.json") << "{}";
  CHECK_FALSE(resolve_resume(out, ckpt, false));  // retrained and replaced
  CHECK_THROWS_WITH(resolve_resume(out, ckpt, true), Catch::Contains("holds a finished model"));
  fs::create_directories(ckpt.dir);
  std::ofstream(ckpt.dir / "state.json") << R"({"step": 42})";
  CHECK(resolve_resume(out, ckpt, true));
  CHECK_THROWS_WITH(resolve_resume(out, ckpt, false), Catch::Contains("holds an unfinished run (step 42)"));
}

TEST_CASE("the weight average follows the hand-computed recurrence, swaps in and out, and checkpoints", "[train]") {
  torch::nn::Linear net(1, 1);
  auto set_weight = [&](float w) {
    torch::NoGradGuard ng;
    net->weight.fill_(w);
    net->bias.fill_(-w);
  };
  WeightEma ema(*net, 0.5, 2);
  set_weight(8);
  ema.update(1);  // before the start step: nothing
  CHECK_FALSE(ema.has_average());
  ema.update(2);  // the start step takes a copy: 8
  set_weight(4);
  ema.update(3);  // 0.5 * 8 + 0.5 * 4 = 6
  set_weight(2);
  ema.update(4);  // 0.5 * 6 + 0.5 * 2 = 4
  CHECK(ema.updates() == 3);
  {
    const WeightEma::Applied averaged(ema);
    CHECK(net->weight.item<float>() == 4.0f);
    CHECK(net->bias.item<float>() == -4.0f);
  }
  CHECK(net->weight.item<float>() == 2.0f);  // the trained weights are back

  const fs::path file = test::temp_dir("train_support_ema") / "ema.pt";
  ema.save(file.string());
  torch::nn::Linear other(1, 1);
  WeightEma restored(*other, 0.5, 2);
  restored.load(file.string());
  CHECK(restored.updates() == 3);
  restored.copy_to_module();
  CHECK(other->weight.item<float>() == 4.0f);
  CHECK(other->bias.item<float>() == -4.0f);

  WeightEma other_decay(*other, 0.9, 2), other_start(*other, 0.5, 3);
  CHECK_THROWS_WITH(other_decay.load(file.string()), Catch::Contains("ema.pt") && Catch::Contains("weight_ema"));
  CHECK_THROWS_WITH(other_start.load(file.string()), Catch::Contains("weight_ema_start"));

  // Through the checkpoint: ema.pt goes with the weights; a checkpoint without one leaves the average empty.
  torch::optim::Adam adam(net->parameters(), torch::optim::AdamOptions(1e-2));
  const fs::path dir = test::temp_dir("train_support_ema_ckpt") / "checkpoint";
  const TrainCheckpoint ckpt{dir};
  ckpt.save(*net, adam, {{"step", 4}}, &ema);
  CHECK(fs::exists(dir / "ema.pt"));
  torch::optim::Adam adam_other(other->parameters(), torch::optim::AdamOptions(1e-2));
  WeightEma resumed(*other, 0.5, 2);
  ckpt.load(*other, adam_other, nlohmann::json::object(), &resumed);
  CHECK(resumed.updates() == 3);
  CHECK(other->weight.item<float>() == 2.0f);  // the trained weights, not the average
  ckpt.save(*net, adam, {{"step", 4}});
  CHECK_FALSE(fs::exists(dir / "ema.pt"));
  WeightEma fresh(*other, 0.5, 2);
  ckpt.load(*other, adam_other, nlohmann::json::object(), &fresh);
  CHECK_FALSE(fresh.has_average());

  torch::nn::Linear wider(2, 1);
  WeightEma mismatched(*wider, 0.5, 2);
  CHECK_THROWS_WITH(mismatched.load(file.string()), Catch::Contains("ema.pt") && Catch::Contains("does not match"));
  CHECK_THROWS(WeightEma(*net, 1.0, 0));
  CHECK_THROWS(WeightEma(*net, 0.9, -1));
}

TEST_CASE("progress helpers", "[train]") {
  CHECK(format_duration(0) == "0m00s");
  CHECK(format_duration(187) == "3m07s");
  CHECK(format_duration(3900) == "1h05m");
  CHECK(format_duration(-1) == "?");

  torch::nn::Linear net(2, 2);
  torch::optim::Adam adam(net->parameters(), torch::optim::AdamOptions(1e-3));
  set_learning_rate(adam, 5e-5);
  for (auto& g : adam.param_groups()) CHECK(static_cast<torch::optim::AdamOptions&>(g.options()).lr() == 5e-5);
}
