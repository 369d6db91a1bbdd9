// Noise schedule values, v-parameterisation, min-SNR weights and DDIM with an
// exact denoiser.
#include <cmath>

#include <gtest/gtest.h>
#include <torch/torch.h>

#include "funphase/core/error.h"
#include "funphase/diffusion/schedule.h"

namespace funphase::diffusion {
namespace {

TEST(NoiseSchedule, AlphaBarByHand) {
  NoiseSchedule s(1000, 1e-4, 0.02);
  // β_t = 1e-4 + (t/1000)·0.0199.
  EXPECT_NEAR(s.beta(1), 1.199e-4, 1e-12);
  EXPECT_NEAR(s.beta(2), 1.398e-4, 1e-12);
  EXPECT_NEAR(s.beta(1000), 0.02, 1e-12);
  EXPECT_EQ(s.alpha_bar(0), 1.0);
  EXPECT_NEAR(s.alpha_bar(1), 1 - 1.199e-4, 1e-12);
  EXPECT_NEAR(s.alpha_bar(2), (1 - 1.199e-4) * (1 - 1.398e-4), 1e-12);
  // Products computed independently (Python, double precision).
  EXPECT_NEAR(s.alpha_bar(500), 0.0780001232003991, 1e-10);
  EXPECT_NEAR(s.alpha_bar(1000), 3.9956019661670615e-05, 1e-12);
  auto gathered = s.alpha_bar(torch::tensor({0, 1, 1000}, torch::kInt64));
  EXPECT_NEAR(gathered[1].item<double>(), 1 - 1.199e-4, 1e-7);
  EXPECT_NEAR(gathered[2].item<double>(), 3.9956e-05, 1e-9);
  EXPECT_THROW(s.alpha_bar(1001), Error);
  EXPECT_THROW(NoiseSchedule(0), Error);
  EXPECT_THROW(NoiseSchedule(10, 0.5, 0.1), Error);
}

TEST(NoiseSchedule, VelocityConversionsRoundTrip) {
  torch::manual_seed(1);
  auto z0 = torch::randn({16, 5, 4}, torch::kFloat64);
  auto eps = torch::randn({16, 5, 4}, torch::kFloat64);
  auto ab = torch::rand({16, 1, 1}, torch::kFloat64) * 0.998 + 0.001;
  auto zt = q_sample(z0, eps, ab);
  auto v = v_target(z0, eps, ab);
  EXPECT_LT((x0_from_v(zt, v, ab) - z0).abs().max().item<double>(), 1e-12);
  EXPECT_LT((eps_from_v(zt, v, ab) - eps).abs().max().item<double>(), 1e-12);
  // ‖v‖² = ‖ε‖²ᾱ + ‖z0‖²(1−ᾱ) − cross term: at ᾱ = 1/2, v = (ε − z0)/√2.
  auto half = torch::full({1, 1, 1}, 0.5, torch::kFloat64);
  EXPECT_LT((v_target(z0, eps, half) - (eps - z0) / std::sqrt(2.0)).abs().max().item<double>(), 1e-12);
}

TEST(NoiseSchedule, MinSnrWeightsForVelocity) {
  // ᾱ = 0.5: SNR 1 -> min(1,5)/2; ᾱ = 0.9: SNR 9 -> 5/10; ᾱ = 0.1: SNR 1/9 -> (1/9)/(10/9).
  auto w = min_snr_v_weight(torch::tensor({0.5, 0.9, 0.1}, torch::kFloat64), 5.0);
  EXPECT_NEAR(w[0].item<double>(), 0.5, 1e-12);
  EXPECT_NEAR(w[1].item<double>(), 0.5, 1e-12);
  EXPECT_NEAR(w[2].item<double>(), 0.1, 1e-12);
}

TEST(NoiseSchedule, DdimTimesteps) {
  EXPECT_EQ(ddim_timesteps(1000, 4), (std::vector<int64_t>{0, 250, 500, 750, 1000}));
  auto ts = ddim_timesteps(1000, 900);
  ASSERT_EQ(ts.size(), 901u);
  EXPECT_EQ(ts.front(), 0);
  EXPECT_EQ(ts.back(), 1000);
  EXPECT_EQ(ts[1], 1);   // ⌊1000/900⌋
  EXPECT_EQ(ts[9], 10);  // ⌊9000/900⌋
  for (size_t i = 1; i < ts.size(); ++i) EXPECT_GT(ts[i], ts[i - 1]);
  EXPECT_EQ(ddim_timesteps(1000, 1000).size(), 1001u);
  EXPECT_THROW(ddim_timesteps(1000, 0), Error);
  EXPECT_THROW(ddim_timesteps(1000, 1001), Error);
}

TEST(NoiseSchedule, RandnIsStandardNormalAndReproducible) {
  std::mt19937_64 a(7), b(7);
  auto x = randn(a, {20001});
  EXPECT_TRUE(torch::equal(x, randn(b, {20001})));
  EXPECT_NEAR(x.mean().item<double>(), 0.0, 0.03);
  EXPECT_NEAR(x.std().item<double>(), 1.0, 0.03);
}

// Data z0 ~ N(μ, σ²) per dimension: the exact posterior mean is
// E[z0 | z_t] = μ + √ᾱ σ² (z_t − √ᾱ μ) / (ᾱ σ² + 1 − ᾱ), and the exact
// velocity v = (√ᾱ z_t − E[z0 | z_t]) / √(1 − ᾱ). Every DDIM step is then
// affine in z_t plus independent noise, so the distribution after sampling
// is Gaussian with a mean and variance that a scalar recursion gives exactly.
// The samples must match that recursion at every step count, and with many
// steps the recursion (and the samples) must reach the data distribution.
// (With few steps DDIM's distribution is narrower than the data's: the
// discretisation, not the implementation.)
struct Moments {
  double mean, std;
};

Moments ddim_moments(const NoiseSchedule& s, double mu, double sigma, int64_t steps, double eta) {
  const auto ts = ddim_timesteps(s.timesteps(), steps);
  double m = 0, var = 1;
  for (int64_t i = steps; i >= 1; --i) {
    const double a = s.alpha_bar(ts[i]), ap = s.alpha_bar(ts[i - 1]);
    const double k = std::sqrt(a) * sigma * sigma / (a * sigma * sigma + 1 - a);
    const double p = k, q = mu * (1 - k * std::sqrt(a));                        // x0 = p z + q
    const double r = (std::sqrt(a) - p) / std::sqrt(1 - a), u = -q / std::sqrt(1 - a);  // v = r z + u
    const double sig = eta * std::sqrt((1 - ap) / (1 - a)) * std::sqrt(std::max(0.0, 1 - a / ap));
    const double c = std::sqrt(std::max(0.0, 1 - ap - sig * sig));
    const double alpha = std::sqrt(ap) * p + c * (std::sqrt(a) * r + std::sqrt(1 - a));
    const double beta = std::sqrt(ap) * q + c * std::sqrt(a) * u;
    m = alpha * m + beta;
    var = alpha * alpha * var + sig * sig;
  }
  return {m, std::sqrt(var)};
}

class DdimGaussian : public ::testing::TestWithParam<std::tuple<int64_t, double>> {};

TEST_P(DdimGaussian, MatchesTheExactRecursionAndTheData) {
  const auto [steps, eta] = GetParam();
  NoiseSchedule schedule(1000, 1e-4, 0.02);
  const double mus[2] = {2.0, -1.0}, sigmas[2] = {0.5, 1.5};
  const auto mu = torch::tensor({2.0f, -1.0f}), sigma = torch::tensor({0.5f, 1.5f});
  VelocityFn exact = [&](const torch::Tensor& zt, int64_t t) {
    const double ab = schedule.alpha_bar(t);
    auto s2 = sigma * sigma;
    auto x0 = mu + std::sqrt(ab) * s2 * (zt - std::sqrt(ab) * mu) / (ab * s2 + 1 - ab);
    return (std::sqrt(ab) * zt - x0) / std::sqrt(1 - ab);
  };
  std::mt19937_64 rng(11);
  auto noise = randn(rng, {8000, 2});
  auto z = ddim_sample(schedule, exact, noise, steps, eta, rng);
  auto mean = z.mean(0), std = z.std(0);
  for (int d = 0; d < 2; ++d) {
    const auto expected = ddim_moments(schedule, mus[d], sigmas[d], steps, eta);
    // Sampling error of 8000 draws: about 1.1 % of the std for both moments.
    EXPECT_NEAR(mean[d].item<double>(), expected.mean, 0.04 * expected.std) << d;
    EXPECT_NEAR(std[d].item<double>(), expected.std, 0.04 * expected.std) << d;
    if (steps >= 900) {  // z_T ~ N(0, I) instead of the true marginal leaves ~√ᾱ_T·μ of bias
      EXPECT_NEAR(expected.mean, mus[d], 0.02 * sigmas[d]) << d;
      EXPECT_NEAR(expected.std, sigmas[d], 0.03 * sigmas[d]) << d;
    }
  }
}

INSTANTIATE_TEST_SUITE_P(StepsAndEta, DdimGaussian,
                         ::testing::Values(std::make_tuple(int64_t{50}, 0.0), std::make_tuple(int64_t{25}, 0.0),
                                           std::make_tuple(int64_t{100}, 1.0), std::make_tuple(int64_t{900}, 0.0),
                                           std::make_tuple(int64_t{1000}, 1.0)));

TEST(Ddim, ExactRecursionConvergesWithSteps) {
  // The recursion itself: more steps, closer to the data's σ = 1.5; 1000
  // steps with η = 1 is ancestral DDPM sampling.
  NoiseSchedule schedule(1000, 1e-4, 0.02);
  double previous = 1e9;
  for (int64_t steps : {5, 25, 100, 1000}) {
    const double err = std::abs(ddim_moments(schedule, -1.0, 1.5, steps, 0.0).std - 1.5);
    EXPECT_LT(err, previous) << steps;
    previous = err;
  }
  EXPECT_LT(previous, 0.01);
  EXPECT_NEAR(ddim_moments(schedule, -1.0, 1.5, 1000, 1.0).std, 1.5, 0.02);
}

TEST(Ddim, DeterministicWithEtaZeroAndCallsEveryStep) {
  NoiseSchedule schedule(100, 1e-4, 0.02);
  VelocityFn zero = [](const torch::Tensor& zt, int64_t) { return torch::zeros_like(zt); };
  std::mt19937_64 a(1), b(2);
  auto noise = torch::ones({3});
  int64_t calls = 0;
  auto z1 = ddim_sample(schedule, zero, noise, 10, 0.0, a, [&](int64_t done, int64_t total) {
    ++calls;
    EXPECT_EQ(total, 10);
  });
  auto z2 = ddim_sample(schedule, zero, noise, 10, 0.0, b);
  EXPECT_EQ(calls, 10);
  EXPECT_TRUE(torch::equal(z1, z2));  // η = 0: the fresh-noise generator is never used
  // v̂ = 0 means ẑ0 = √ᾱ z_t: one step from t = T gives √ᾱ_T · 1.
  std::mt19937_64 c(3);
  auto one = ddim_sample(schedule, zero, noise, 1, 0.0, c);
  EXPECT_NEAR(one[0].item<double>(), std::sqrt(schedule.alpha_bar(100)), 1e-6);
  EXPECT_THROW(ddim_sample(schedule, zero, noise, 10, -1.0, c), Error);
}

}  // namespace
}  // namespace funphase::diffusion
