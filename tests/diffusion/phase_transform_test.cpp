// Eq. 9 and its inverse, and the latent standardisation.
#include <cmath>

#include <gtest/gtest.h>
#include <torch/torch.h>

#include "funphase/core/error.h"
#include "funphase/diffusion/phase_transform.h"
#include "support/test_support.h"

namespace funphase::diffusion {
namespace {

constexpr int64_t kLatentLength = 32;

double wrapped_difference(double a, double b) {
  double d = std::fmod(a - b, 1.0);
  if (d > 0.5) d -= 1;
  if (d < -0.5) d += 1;
  return d;
}

TEST(PhaseTransform, MaxFrequencyIsHalfTheLatentLengthOverTwoPi) {
  EXPECT_NEAR(max_frequency(32), 16.0 / (2 * M_PI), 1e-12);
  EXPECT_NEAR(max_frequency(256), 128.0 / (2 * M_PI), 1e-12);
}

TEST(PhaseTransform, HandComputedValues) {
  const double f_max = max_frequency(kLatentLength);
  nn::PhaseParams p{torch::tensor({0.25f, 0.0f}).view({1, 2}), torch::tensor({2.0f, 1.5f}).view({1, 2}),
                    torch::tensor({static_cast<float>(f_max / 2), static_cast<float>(0.8413447460685429 * f_max)}).view({1, 2}),
                    torch::tensor({-0.7f, 3.0f}).view({1, 2})};
  auto t = params_to_tokens(p, f_max, true);  // [1, 2, 4]
  ASSERT_EQ(t.sizes(), (std::vector<int64_t>{1, 2, 4}));
  // s = 0.25: (a cos 90°, a sin 90°) = (0, 2); f = f_max/2: probit(0.5) = 0.
  EXPECT_NEAR(t[0][0][0].item<double>(), 0.0, 1e-6);
  EXPECT_NEAR(t[0][0][1].item<double>(), 2.0, 1e-6);
  EXPECT_NEAR(t[0][0][2].item<double>(), 0.0, 1e-6);
  EXPECT_NEAR(t[0][0][3].item<double>(), -0.7, 1e-6);
  // s = 0: (1.5, 0); Φ(1) = 0.8413447: probit = 1.
  EXPECT_NEAR(t[0][1][0].item<double>(), 1.5, 1e-6);
  EXPECT_NEAR(t[0][1][1].item<double>(), 0.0, 1e-6);
  EXPECT_NEAR(t[0][1][2].item<double>(), 1.0, 1e-4);
  EXPECT_NEAR(t[0][1][3].item<double>(), 3.0, 1e-6);
}

TEST(PhaseTransform, RoundTripRecoversParameters) {
  torch::manual_seed(3);
  const double f_max = max_frequency(kLatentLength);
  const int64_t B = 64, C = 8;
  nn::PhaseParams p{torch::rand({B, C}) - 0.5, torch::rand({B, C}) * 3 + 0.05,
                    (torch::rand({B, C}) * 0.98 + 0.01) * f_max, torch::randn({B, C}) * 2};
  auto back = tokens_to_params(params_to_tokens(p, f_max, true), f_max, true);
  EXPECT_LT((back.amplitude - p.amplitude).abs().max().item<double>(), 1e-5);
  EXPECT_LT((back.frequency - p.frequency).abs().max().item<double>(), 1e-4 * f_max);
  EXPECT_LT((back.offset - p.offset).abs().max().item<double>(), 1e-6);
  auto ds = back.shift - p.shift;
  ds = ds - torch::round(ds);  // periodic: equal modulo one cycle
  EXPECT_LT(ds.abs().max().item<double>(), 1e-5);
  // Without the transform the tokens are the parameters themselves.
  auto raw = params_to_tokens(p, f_max, false);
  EXPECT_TRUE(torch::equal(raw.select(-1, 2), p.frequency));
  auto raw_back = tokens_to_params(raw, f_max, false);
  EXPECT_LT((raw_back.shift - p.shift).abs().max().item<double>(), 1e-6);
}

TEST(PhaseTransform, PhaseBoundaryIsContinuous) {
  // s just below +0.5 and just above -0.5 are the same phase: the Cartesian
  // tokens must be close although s jumps by almost 1.
  const double f_max = max_frequency(kLatentLength);
  nn::PhaseParams p{torch::tensor({0.4999f, -0.4999f, 0.9999f, 0.0001f}).view({1, 4}), torch::ones({1, 4}),
                    torch::full({1, 4}, static_cast<float>(f_max / 3)), torch::zeros({1, 4})};
  auto t = params_to_tokens(p, f_max, true)[0];
  EXPECT_LT((t[0] - t[1]).norm().item<double>(), 2e-3);
  EXPECT_LT((t[2] - t[3]).norm().item<double>(), 2e-3);
  EXPECT_NEAR(t[0][0].item<double>(), -1.0, 1e-6);  // s = ±0.5: cos = −1
  auto back = tokens_to_params(t.unsqueeze(0), f_max, true);
  for (int c = 0; c < 4; ++c) {
    EXPECT_NEAR(wrapped_difference(back.shift[0][c].item<double>(), p.shift[0][c].item<double>()), 0.0, 1e-5) << c;
    EXPECT_GT(back.shift[0][c].item<double>(), -0.5 - 1e-7);
    EXPECT_LE(back.shift[0][c].item<double>(), 0.5 + 1e-7);
  }
}

TEST(PhaseTransform, FrequenciesAtTheBoundsAreClampedAndFinite) {
  const double f_max = max_frequency(kLatentLength);
  nn::PhaseParams p{torch::zeros({1, 3}), torch::ones({1, 3}),
                    torch::tensor({0.0f, static_cast<float>(f_max), static_cast<float>(2 * f_max)}).view({1, 3}),
                    torch::zeros({1, 3})};
  auto t = params_to_tokens(p, f_max, true);
  EXPECT_TRUE(torch::isfinite(t).all().item<bool>());
  const double bound = std::sqrt(2.0) * 2.6297417762102;  // probit(1 − 1e-4) = √2 erfinv(1 − 2e-4) = 3.7190
  EXPECT_NEAR(t[0][0][2].item<double>(), -bound, 1e-3);
  EXPECT_NEAR(t[0][1][2].item<double>(), bound, 1e-3);
  EXPECT_NEAR(t[0][2][2].item<double>(), bound, 1e-3);  // above the bound: clamped too
  auto back = tokens_to_params(t, f_max, true);
  EXPECT_NEAR(back.frequency[0][0].item<double>(), 0.0, 2e-4 * f_max);
  EXPECT_NEAR(back.frequency[0][1].item<double>(), f_max, 2e-4 * f_max);
  // Any real token decodes to a frequency inside [0, f_max].
  auto far = tokens_to_params(torch::tensor({0.0f, 0.0f, 40.0f, 0.0f, 0.0f, 0.0f, -40.0f, 0.0f}).view({1, 2, 4}), f_max, true);
  EXPECT_NEAR(far.frequency[0][0].item<double>(), f_max, 1e-6);
  EXPECT_NEAR(far.frequency[0][1].item<double>(), 0.0, 1e-6);
  EXPECT_NEAR(far.amplitude[0][0].item<double>(), kAmplitudeEps, 1e-9);  // a = 0 comes back as ε
  // The raw ablation clamps and wraps out-of-domain samples.
  auto raw = tokens_to_params(torch::tensor({0.75f, -1.0f, 99.0f, 2.0f}).view({1, 1, 4}), f_max, false);
  EXPECT_NEAR(raw.shift.item<double>(), -0.25, 1e-6);
  EXPECT_EQ(raw.amplitude.item<double>(), 0.0);
  EXPECT_NEAR(raw.frequency.item<double>(), f_max, 1e-6);
}

TEST(PhaseTransform, InverseHasFiniteGradients) {
  const double f_max = max_frequency(kLatentLength);
  funphase::testing::expect_gradient_matches(
      [&](const torch::Tensor& x) {
        auto p = tokens_to_params(x, f_max, true);
        return torch::stack({p.amplitude, p.shift, p.frequency, p.offset}, -1);
      },
      torch::tensor({0.3, -0.8, 0.4, 1.0, -1.2, 0.1, -2.0, 0.5}).view({1, 2, 4}));
}

TEST(LatentStats, StandardisesToZeroMeanUnitStdAndRoundTrips) {
  torch::manual_seed(5);
  auto tokens = torch::randn({200, 3, 4}) * torch::tensor({1.0f, 5.0f, 0.1f, 2.0f}) + 7;
  tokens.select(2, 3).select(1, 0).fill_(2.5f);  // one constant component
  auto stats = LatentStats::compute(tokens);
  auto z = stats.standardize(tokens);
  EXPECT_LT(z.mean(0).abs().max().item<double>(), 1e-4);
  auto spread = z.std(0, false);
  spread[0][3] = 1;  // the constant component stays 0 (floored std), not nan
  EXPECT_LT((spread - 1).abs().max().item<double>(), 1e-4);
  EXPECT_TRUE(torch::isfinite(z).all().item<bool>());
  EXPECT_LT((stats.destandardize(z) - tokens).abs().max().item<double>(), 1e-4);

  auto dir = funphase::testing::temp_dir("latent_stats");
  save_latent_stats(dir, stats);
  auto loaded = load_latent_stats(dir);
  EXPECT_TRUE(torch::allclose(loaded.mean, stats.mean));
  EXPECT_TRUE(torch::allclose(loaded.std, stats.std));
  std::filesystem::remove_all(dir);
  EXPECT_THROW(load_latent_stats(dir), InputError);
}

}  // namespace
}  // namespace funphase::diffusion
