// The diffusion transformer, the EMA and overfitting a tiny latent set.
#include <cmath>
#include <string>

#include <gtest/gtest.h>
#include <torch/torch.h>

#include "funphase/core/error.h"
#include "funphase/diffusion/config.h"
#include "funphase/diffusion/dit.h"
#include "funphase/diffusion/schedule.h"

namespace funphase::diffusion {
namespace {

DiffusionModelConfig tiny(int64_t tokens = 4, int64_t token_dim = 4, int64_t classes = 2) {
  DiffusionModelConfig c;
  c.dim = 32;
  c.blocks = 2;
  c.heads = 2;
  c.mlp_ratio = 2;
  c.time_dim = 32;
  c.class_dim = 8;
  c.context_dim = 16;
  c.cond_dim = 32;
  c.tokens = tokens;
  c.token_dim = token_dim;
  c.classes = classes;
  return c;
}

TEST(DiffusionTransformer, SinusoidalEmbeddingByHand) {
  auto e = sinusoidal_embedding(torch::tensor({0.0f, 1.0f}), 4);  // ω = (1, 0.01)
  EXPECT_NEAR(e[0][0].item<double>(), 0.0, 1e-7);
  EXPECT_NEAR(e[0][2].item<double>(), 1.0, 1e-7);
  EXPECT_NEAR(e[1][0].item<double>(), std::sin(1.0), 1e-6);
  EXPECT_NEAR(e[1][1].item<double>(), std::sin(0.01), 1e-6);
  EXPECT_NEAR(e[1][3].item<double>(), std::cos(0.01), 1e-6);
}

TEST(DiffusionTransformer, ShapesZeroInitAndContextMask) {
  torch::manual_seed(0);
  DiffusionTransformer model(tiny());
  auto z = torch::randn({3, 4, 4});
  auto t = torch::tensor({1, 500, 1000}, torch::kInt64);
  auto cls = torch::tensor({0, 1, 2}, torch::kInt64);
  auto v = model->forward(z, t, cls);
  EXPECT_EQ(v.sizes(), z.sizes());
  EXPECT_EQ(v.abs().max().item<double>(), 0.0);  // adaLN-Zero: the untrained model predicts v = 0
  // Perturb every weight so the conditioning matters, then check the mask.
  {
    torch::NoGradGuard g;
    for (auto& p : model->parameters()) p.add_(torch::randn_like(p) * 0.1);
  }
  auto ctx = torch::randn({3, 4, 4});
  auto none = model->forward(z, t, cls);
  auto masked = model->forward(z, t, cls, ctx, torch::tensor({false, true, false}));
  auto full = model->forward(z, t, cls, ctx);
  EXPECT_TRUE(torch::allclose(masked[0], none[0], 1e-5, 1e-6));
  EXPECT_TRUE(torch::allclose(masked[1], full[1], 1e-5, 1e-6));
  EXPECT_GT((full[0] - none[0]).abs().max().item<double>(), 1e-4);  // the context changes the prediction
  auto other_class = model->forward(z, t, torch::tensor({1, 1, 2}, torch::kInt64));
  EXPECT_GT((other_class[0] - none[0]).abs().max().item<double>(), 1e-4);
  EXPECT_THROW(DiffusionTransformer([] { auto c = tiny(); c.heads = 3; return c; }()), Error);
}

TEST(DiffusionTransformer, PaperPresetHasAboutTenMillionParameters) {
  auto config = load_diffusion_preset("paper").model;
  config.tokens = 256;    // the paper autoencoder's channels
  config.token_dim = 4;
  config.classes = 100;   // 100STYLE
  DiffusionTransformer model(config);
  const auto n = model->parameter_count();
  std::printf("paper diffusion preset: %lld parameters\n", static_cast<long long>(n));
  EXPECT_GT(n, 9'000'000);
  EXPECT_LT(n, 11'000'000);
  // The CPU presets are much smaller.
  auto small = load_diffusion_preset("small").model;
  small.tokens = 32;
  small.token_dim = 4;
  small.classes = 5;
  EXPECT_LT(DiffusionTransformer(small)->parameter_count(), n / 5);
  EXPECT_THROW(load_diffusion_preset("huge"), Error);
}

TEST(DiffusionTrainOptions, EveryPresetIsValidAndEachBadValueIsNamed) {
  for (const char* preset : {"tiny", "small", "paper"}) EXPECT_NO_THROW(load_diffusion_preset(preset).train.validate());
  const DiffusionTrainOptions good = load_diffusion_preset("tiny").train;
  auto message = [&](auto edit) {
    DiffusionTrainOptions o = good;
    edit(o);
    try {
      o.validate();
    } catch (const Error& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_EQ(message([](auto& o) { o.steps = 0; }), "diffusion training options: steps must be >= 1 (got 0)");
  EXPECT_EQ(message([](auto& o) { o.context_drop = 1.5; }),
            "diffusion training options: context_drop must be in [0, 1] (got 1.5)");
  EXPECT_EQ(message([](auto& o) { o.ema_decay = 1.0; }), "diffusion training options: ema_decay must be in [0, 1) (got 1)");
  EXPECT_EQ(message([](auto& o) { o.beta_max = 2.0; }),
            "diffusion training options: beta_min and beta_max must satisfy 0 < beta_min <= beta_max < 1 (got 0.0001 and 2)");
  EXPECT_EQ(message([](auto& o) { o.lr = -1; }), "diffusion training options: lr must be a positive number (got -1)");
}

TEST(Ema, UpdateArithmetic) {
  auto model = torch::nn::Linear(1, 1);
  auto ema = torch::nn::Linear(1, 1);
  {
    torch::NoGradGuard g;
    model->weight.fill_(1.0);
    model->bias.fill_(-2.0);
    ema->weight.fill_(0.0);
    ema->bias.fill_(0.0);
  }
  // Step 0: d = min(0.999, 1/10) = 0.1 -> ema = 0.1·0 + 0.9·1.
  EXPECT_NEAR(ema_update(*ema, *model, 0.999, 0), 0.1, 1e-12);
  EXPECT_NEAR(ema->weight.item<double>(), 0.9, 1e-6);
  EXPECT_NEAR(ema->bias.item<double>(), -1.8, 1e-6);
  // Late step: d = decay = 0.5 -> halfway.
  EXPECT_NEAR(ema_update(*ema, *model, 0.5, 1000), 0.5, 1e-12);
  EXPECT_NEAR(ema->weight.item<double>(), 0.95, 1e-6);
  EXPECT_NEAR(ema->bias.item<double>(), -1.9, 1e-6);
}

// Two classes, one latent each: after training, DDIM samples of a class land
// on its latent (the model memorises the data set) and not on the other.
TEST(DiffusionTransformer, OverfitsATinyDatasetAndSamplesIt) {
  torch::manual_seed(0);
  auto config = tiny(4, 4, 2);
  DiffusionTransformer model(config);
  NoiseSchedule schedule(1000, 1e-4, 0.02);
  auto data = torch::tensor({1.0f, -1.0f, 0.5f, 0.0f, 1.5f, 1.0f, -0.5f, 0.3f, -1.0f, 0.2f, 0.8f, -1.2f,
                             0.0f, 0.7f, -0.3f, 1.1f})
                  .view({1, 4, 4});
  auto points = torch::cat({data, -data});  // class 0, class 1
  torch::optim::AdamW opt(model->parameters(), torch::optim::AdamWOptions(2e-3).weight_decay(0.0));
  std::mt19937_64 rng(1);
  const int64_t B = 32;
  for (int64_t step = 0; step < 600; ++step) {
    std::vector<int64_t> cls, ts;
    for (int64_t b = 0; b < B; ++b) {
      cls.push_back(static_cast<int64_t>(rng() % 2));
      ts.push_back(1 + static_cast<int64_t>(rng() % 1000));
    }
    auto c = torch::tensor(cls, torch::kInt64);
    auto z0 = points.index_select(0, c);
    auto eps = randn(rng, {B, 4, 4});
    auto t = torch::tensor(ts, torch::kInt64);
    auto ab = schedule.alpha_bar(t).view({B, 1, 1});
    auto v = model->forward(q_sample(z0, eps, ab), t, c);
    auto loss = (min_snr_v_weight(ab.view({B}), 5.0) * (v - v_target(z0, eps, ab)).pow(2).mean({1, 2})).mean();
    opt.zero_grad();
    loss.backward();
    opt.step();
  }
  torch::NoGradGuard g;
  model->eval();
  for (int64_t k = 0; k < 2; ++k) {
    VelocityFn fn = [&](const torch::Tensor& z, int64_t t) {
      return model->forward(z, torch::full({z.size(0)}, t, torch::kInt64), torch::full({z.size(0)}, k, torch::kInt64));
    };
    std::mt19937_64 r(100 + static_cast<uint64_t>(k));
    auto samples = ddim_sample(schedule, fn, randn(r, {16, 4, 4}), 50, 0.0, r);
    auto own = (samples - points[k]).pow(2).mean({1, 2}).sqrt().mean().item<double>();
    auto other = (samples - points[1 - k]).pow(2).mean({1, 2}).sqrt().mean().item<double>();
    EXPECT_LT(own, 0.25) << "class " << k;
    EXPECT_GT(other, 0.8) << "class " << k;
  }
}

}  // namespace
}  // namespace funphase::diffusion
