// VQ-VAE modules: shapes, the EMA-reset quantiser against hand computation, straight-through gradients,
// holistic variant, and the paper preset's forward/backward with its parameter count.
// libtorch first: its glog defines CHECK, and Catch's CHECK must be the one that stays defined.
#include <torch/torch.h>
// clang-format off
#include <catch2/catch.hpp>
// clang-format on

#include <iostream>

#include "pipeline/model/vqvae.h"
#include "pipeline/model/vqvae_config.h"
#include "pipeline/model/vqvae_modules.h"
#include "pipeline/model/vqvae_parts.h"

using namespace ego4o::model;

namespace {

VqvaeConfig tiny(VqvaeMode mode = VqvaeMode::kPart) {
  VqvaeConfig c;
  c.mode = mode;
  c.width = 16;
  c.code_dim = mode == VqvaeMode::kPart ? 4 : 24;
  c.codebook_size = mode == VqvaeMode::kPart ? 8 : 48;
  return c;
}

// One thread: the models here are tiny, and on a shared 2-core machine spin-waiting threads dominate otherwise.
void threads() { torch::set_num_threads(1); }

int64_t conv_params(int64_t in, int64_t out, int64_t k) { return in * out * k + out; }

// Parameter count of the architecture written out by hand (ego4o-code.md §1), to catch a wrong layer.
int64_t expected_parameters(const VqvaeConfig& c) {
  const int64_t w = c.width;
  const int64_t resnet = c.depth * (conv_params(w, w, 3) + conv_params(w, w, 1));
  int64_t total = 0;
  std::vector<int64_t> dims;
  if (c.mode == VqvaeMode::kPart) {
    for (int d : c.part_dims) dims.push_back(d);
  } else {
    dims.push_back(263);
  }
  for (int64_t in : dims) {
    total += conv_params(in, w, 3) + c.down_t * (conv_params(w, w, 4) + resnet) + conv_params(w, c.code_dim, 3);
  }
  total += conv_params(c.latent_channels(), w, 3) + c.down_t * (resnet + conv_params(w, w, 3)) + conv_params(w, w, 3) +
           conv_params(w, 263, 3);
  return total;
}

}  // namespace

TEST_CASE("encoder divides time by 4, decoder restores it", "[vqvae]") {
  threads();
  torch::manual_seed(1);
  Resnet1D res(8, 3, 3);
  CHECK((res->dilations() == std::vector<int64_t>{9, 3, 1}));
  Encoder enc(60, 16, 4, 2, 3, 3);
  Decoder dec(24, 16, 263, 2, 3, 3);
  for (int64_t t : {16, 148}) {
    const auto z = enc->forward(torch::randn({2, 60, t}));
    CHECK((z.sizes().vec() == std::vector<int64_t>{2, 4, t / 4}));
    const auto y = dec->forward(torch::randn({2, 24, t / 4}));
    CHECK((y.sizes().vec() == std::vector<int64_t>{2, 263, t}));
  }
}

TEST_CASE("residual dropout acts in training mode only", "[vqvae]") {
  threads();
  torch::manual_seed(3);
  ResBlock plain(8, 3);
  ResBlock dropped(8, 3, 0.5);
  // Same weights in both, so any difference is the dropout.
  torch::NoGradGuard ng;
  auto dropped_params = dropped->named_parameters();
  for (const auto& p : plain->named_parameters()) dropped_params[p.key()].copy_(p.value());
  const auto x = torch::randn({2, 8, 20});
  const auto branch = plain->forward(x) - x;
  dropped->train();
  const auto y = dropped->forward(x) - x;
  // Inverted dropout: each branch output is either 0 or doubled (p = 0.5).
  const auto zeroed = (y == 0).to(torch::kFloat).mean().item<double>();
  CHECK(zeroed > 0.3);
  CHECK(zeroed < 0.7);
  const auto kept = y != 0;
  CHECK(torch::allclose(y.masked_select(kept), 2 * branch.masked_select(kept), 1e-5, 1e-6));
  dropped->eval();
  CHECK(torch::allclose(dropped->forward(x), plain->forward(x)));
  // The model builds its residual blocks with the config's dropout.
  auto c = tiny();
  c.train.dropout = 0.5;
  auto m = make_vqvae(c);
  const auto f = torch::randn({2, 16, 263});
  m->eval();
  const auto idx = m->forward(f).indices;
  CHECK(torch::equal(m->decode_indices(idx), m->decode_indices(idx)));
  m->train();
  CHECK_FALSE(torch::allclose(m->decode_indices(idx), m->decode_indices(idx), 1e-4, 1e-5));
}

TEST_CASE("the quantiser picks the nearest code (brute force)", "[vqvae][quantiser]") {
  threads();
  torch::manual_seed(2);
  QuantizerEMAReset q(64, 5, 0.99);
  CHECK_FALSE(q->initialised());
  q->init_codebook(torch::randn({200, 5}));
  CHECK(q->initialised());
  const auto x = torch::randn({300, 5});
  const auto idx = q->nearest(x);
  const auto cb = q->codebook();
  for (int64_t i = 0; i < x.size(0); ++i) {
    const auto d = (cb - x[i]).pow(2).sum(1);
    REQUIRE(idx[i].item<int64_t>() == d.argmin().item<int64_t>());
  }
  CHECK(torch::equal(q->dequantize(idx), cb.index_select(0, idx)));
  // The initial codebook is the first K rows of the first batch when the batch has enough rows.
  QuantizerEMAReset q2(4, 3, 0.99);
  const auto first = torch::randn({10, 3});
  q2->init_codebook(first);
  CHECK(torch::equal(q2->codebook(), first.narrow(0, 0, 4)));
  CHECK(torch::allclose(q2->code_count(), torch::ones({4})));
  // A short batch is tiled with small noise.
  QuantizerEMAReset q3(8, 3, 0.99);
  q3->init_codebook(first.narrow(0, 0, 3));
  CHECK(torch::allclose(q3->codebook().narrow(0, 3, 3), first.narrow(0, 0, 3), 0, 0.05));
  CHECK_FALSE(torch::equal(q3->codebook().narrow(0, 3, 3), first.narrow(0, 0, 3)));
}

TEST_CASE("the EMA update matches a hand-computed step", "[vqvae][quantiser]") {
  threads();
  QuantizerEMAReset q(3, 2, 0.9);
  q->init_codebook(torch::tensor({{0.f, 0.f}, {10.f, 0.f}, {0.f, 10.f}}));
  // Batch of 4 encodings: two near code 0, two near code 1, none near code 2.
  const auto x = torch::tensor({{1.f, 0.f}, {0.f, 1.f}, {9.f, 1.f}, {11.f, -1.f}});
  const auto idx = q->nearest(x);
  REQUIRE(torch::equal(idx, torch::tensor({0, 0, 1, 1}, torch::kLong)));
  const auto ppl = q->update_codebook(x, idx);
  // code_sum = 0.9 * old + 0.1 * batch sums; code_count = 0.9 * 1 + 0.1 * n.
  const auto sum_expected = torch::tensor({{0.9f * 0 + 0.1f * 1, 0.9f * 0 + 0.1f * 1},
                                           {0.9f * 10 + 0.1f * 20, 0.9f * 0 + 0.1f * 0},
                                           {0.9f * 0, 0.9f * 10}});
  const auto count_expected = torch::tensor({1.1f, 1.1f, 0.9f});
  CHECK(torch::allclose(q->code_sum(), sum_expected, 1e-6, 1e-6));
  CHECK(torch::allclose(q->code_count(), count_expected, 1e-6, 1e-6));
  // Codes 0, 1 (count >= 1): sum / count. Code 2 (count 0.9 < 1): dead, reset to batch row 2.
  CHECK(torch::allclose(q->codebook()[0], sum_expected[0] / 1.1f, 1e-6, 1e-6));
  CHECK(torch::allclose(q->codebook()[1], sum_expected[1] / 1.1f, 1e-6, 1e-6));
  CHECK(torch::equal(q->codebook()[2], x[2]));
  // Two codes used equally: perplexity 2.
  CHECK(ppl.item<double>() == Approx(2.0).epsilon(1e-5));
  CHECK(q->usage() == Approx(2.0 / 3.0));
}

TEST_CASE("dead codes are re-seeded from the encoder outputs in training", "[vqvae][quantiser]") {
  threads();
  torch::manual_seed(3);
  QuantizerEMAReset q(4, 3, 0.99);
  q->train();
  const auto z0 = torch::randn({2, 3, 4});  // 8 rows
  q->forward(z0);                           // initialises from z0's rows and updates
  // Make code 3 dead and far from everything.
  {
    torch::NoGradGuard ng;
    q->codebook()[3].fill_(100.f);
    q->code_count()[3] = 0.5f;
  }
  const auto z1 = torch::randn({2, 3, 4});
  const auto r = q->forward(z1);
  CHECK((r.indices != 3).all().item<bool>());
  // Row k of the flattened (batch, time) encodings: row 3 = batch 0, time 3.
  CHECK(torch::equal(q->codebook()[3], z1.index({0, torch::indexing::Slice(), 3})));
  // Eval mode leaves the codebook alone.
  q->eval();
  const auto before = q->codebook().clone();
  q->forward(torch::randn({2, 3, 4}));
  CHECK(torch::equal(before, q->codebook()));
}

TEST_CASE("straight-through gradient reaches every encoder", "[vqvae]") {
  threads();
  torch::manual_seed(4);
  QuantizerEMAReset q(4, 3, 0.99);  // 8 encodings, 4 codes: half of them are not codes themselves
  q->train();
  const auto z = torch::randn({2, 3, 4}, torch::requires_grad());
  const auto r = q->forward(z);
  r.quantised.sum().backward();
  CHECK(torch::allclose(z.grad(), torch::ones_like(z)));
  CHECK(r.commit.item<double>() > 0);

  auto m = make_vqvae(tiny());
  m->train();
  const auto x = torch::randn({2, 16, 263});
  const auto out = m->forward(x);
  torch::mse_loss(out.recon, x).backward();  // reconstruction only: the gradient must pass the quantiser
  for (int p = 0; p < m->num_parts(); ++p) {
    for (const auto& prm : m->encoder(p).parameters()) {
      REQUIRE(prm.grad().defined());
      CHECK(prm.grad().abs().sum().item<double>() > 0);
    }
  }
  for (const auto& b : m->buffers()) CHECK_FALSE(b.requires_grad());
}

TEST_CASE("part model interface: shapes, latents, decode paths", "[vqvae]") {
  threads();
  torch::manual_seed(5);
  const auto cfg = tiny();
  auto m = make_vqvae(cfg);
  REQUIRE(m->kind() == "vqvae-part");
  REQUIRE(m->num_parts() == 6);
  CHECK(m->parameter_count() == expected_parameters(cfg));
  m->train();
  const auto x = torch::randn({3, 16, 263});
  auto out = m->forward(x);
  CHECK((out.recon.sizes() == torch::IntArrayRef({3, 16, 263})));
  CHECK((out.indices.sizes() == torch::IntArrayRef({3, 6, 4})));
  CHECK((out.perplexity.sizes() == torch::IntArrayRef({6})));
  for (int p = 0; p < 6; ++p) CHECK(m->quantizer(p).initialised());

  m->eval();
  const auto lat = m->encode_latents(x);
  CHECK((lat.sizes() == torch::IntArrayRef({3, 6 * 4, 4})));
  // Each part's latent has unit Frobenius norm over its d x T' window, per sample.
  for (int p = 0; p < 6; ++p) {
    const auto n = lat.narrow(1, p * 4, 4).flatten(1).norm(2, 1);
    CHECK(torch::allclose(n, torch::ones({3}), 1e-5, 1e-5));
  }
  const auto idx = m->encode(x);
  CHECK((idx.sizes() == torch::IntArrayRef({3, 6, 4})));
  CHECK(idx.scalar_type() == torch::kLong);
  const auto q = m->dequantize(idx);
  CHECK(q.sizes() == lat.sizes());
  CHECK(torch::equal(q.narrow(1, 8, 4)[1].select(1, 2), m->codebook(2)[idx[1][2][2].item<int64_t>()]));
  // Eval forward = decode(encode): the straight-through value is the code itself.
  torch::NoGradGuard ng;
  out = m->forward(x);
  CHECK(torch::equal(out.indices, idx));
  CHECK(torch::allclose(out.recon, m->decode_indices(idx), 1e-5, 1e-6));
  CHECK((m->decode_latents(q).sizes() == torch::IntArrayRef({3, 16, 263})));
  CHECK_THROWS_AS(m->forward(torch::randn({1, 15, 263})), std::invalid_argument);
  CHECK_THROWS_AS(m->forward(torch::randn({1, 16, 262})), std::invalid_argument);
  CHECK_THROWS(m->decode_latents(torch::randn({1, 23, 4})));
}

TEST_CASE("holistic model shapes", "[vqvae][holistic]") {
  threads();
  torch::manual_seed(6);
  const auto cfg = tiny(VqvaeMode::kHolistic);
  auto m = make_vqvae(cfg);
  REQUIRE(m->kind() == "vqvae-holistic");
  REQUIRE(m->num_parts() == 1);
  CHECK(m->parameter_count() == expected_parameters(cfg));
  CHECK(m->part_indices(0).size() == 263u);
  m->train();
  const auto x = torch::randn({2, 32, 263});
  const auto out = m->forward(x);
  CHECK((out.recon.sizes() == torch::IntArrayRef({2, 32, 263})));
  CHECK((out.indices.sizes() == torch::IntArrayRef({2, 1, 8})));
  m->eval();
  const auto idx = m->encode(x);
  CHECK((idx.sizes() == torch::IntArrayRef({2, 1, 8})));
  CHECK((m->dequantize(idx).sizes() == torch::IntArrayRef({2, 24, 8})));
  CHECK((m->decode_indices(idx).sizes() == torch::IntArrayRef({2, 32, 263})));
  CHECK_THROWS(PartVqvaeImpl(cfg));
  CHECK_THROWS(HolisticVqvaeImpl(tiny()));
}

TEST_CASE("paper preset: forward and backward, parameter count", "[vqvae][paper]") {
  threads();
  torch::manual_seed(7);
  for (const char* file : {"vqvae-paper.yaml", "vqvae-holistic-paper.yaml"}) {
    const auto cfg = load_vqvae_config(std::string(EGO4O_SOURCE_DIR) + "/configs/model/" + file);
    auto m = make_vqvae(cfg);
    const auto n = m->parameter_count();
    std::cout << file << ": " << m->kind() << ", " << n << " parameters (" << n / 1e6 << " M), codebooks "
              << m->num_parts() << " x " << cfg.codebook_size << " x " << cfg.code_dim << "\n";
    CHECK(n == expected_parameters(cfg));
    m->train();
    const auto x = torch::randn({1, 16, 263});
    const auto out = m->forward(x);
    const auto loss = torch::mse_loss(out.recon, x) + out.commit;
    loss.backward();
    CHECK(std::isfinite(loss.item<double>()));
    CHECK((out.indices.sizes() == torch::IntArrayRef({1, m->num_parts(), 4})));
    CHECK(m->encoder(0).parameters().front().grad().abs().sum().item<double>() > 0);
  }
}
