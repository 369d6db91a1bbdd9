#include "funphase/nn/phase_layer.h"

#include <cmath>

#include <gtest/gtest.h>
#include <torch/torch.h>

#include "support/test_support.h"

using namespace funphase;
using namespace funphase::nn;

namespace {

constexpr int64_t kLength = 32;

// Channel c: A_c sin(k_c τ − 2π s_c) + B_c on τ_n = 2π n / N.
struct Sinusoid {
  int64_t bins;
  double amplitude, shift, offset;
};

torch::Tensor make_latent(const std::vector<Sinusoid>& channels) {
  torch::Tensor tau = torch::arange(kLength, torch::kFloat64) * (2 * M_PI / kLength);
  std::vector<torch::Tensor> rows;
  for (const auto& s : channels) rows.push_back(s.amplitude * torch::sin(s.bins * tau - 2 * M_PI * s.shift) + s.offset);
  return torch::stack(rows).unsqueeze(0);  // [1,C,N]
}

// Phase regressor set to the Fourier projection at bin k: v0 = Σ l sin(kτ) ∝ cos θ,
// v1 = −Σ l cos(kτ) ∝ sin θ, so atan2(v1, v0) = θ = 2π s.
void set_regressor_to_bins(PhaseLayer& layer, const std::vector<Sinusoid>& channels) {
  torch::NoGradGuard no_grad;
  torch::Tensor tau = torch::arange(kLength, torch::kFloat64) * (2 * M_PI / kLength);
  for (size_t c = 0; c < channels.size(); ++c) {
    layer->shift_weight[c][0].copy_(torch::sin(channels[c].bins * tau));
    layer->shift_weight[c][1].copy_(-torch::cos(channels[c].bins * tau));
  }
  layer->shift_bias.zero_();
}

}  // namespace

TEST(PhaseLayer, RecoversIntegerBinSinusoids) {
  std::vector<Sinusoid> channels = {{1, 1.0, 0.1, 0.0}, {3, 0.5, -0.3, 2.0}, {7, 2.5, 0.45, -1.0}, {15, 0.2, 0.0, 0.3}};
  PhaseLayer layer(4, kLength);
  layer->to(torch::kFloat64);
  set_regressor_to_bins(layer, channels);
  PhaseParams p = layer(make_latent(channels));
  for (int64_t c = 0; c < 4; ++c) {
    EXPECT_NEAR(p.frequency[0][c].item<double>(), channels[c].bins / (2 * M_PI), 1e-12) << c;
    EXPECT_NEAR(p.amplitude[0][c].item<double>(), channels[c].amplitude, 1e-10) << c;
    EXPECT_NEAR(p.offset[0][c].item<double>(), channels[c].offset, 1e-12) << c;
    EXPECT_NEAR(p.shift[0][c].item<double>(), channels[c].shift, 1e-12) << c;
  }
  EXPECT_NEAR(layer->max_frequency(), 0.5 * kLength / (2 * M_PI), 1e-15);
}

TEST(PhaseLayer, RebuildReproducesTheSinusoid) {
  std::vector<Sinusoid> channels = {{2, 1.5, 0.2, 0.5}, {5, 0.7, -0.45, -0.25}};
  PhaseLayer layer(2, kLength);
  layer->to(torch::kFloat64);
  set_regressor_to_bins(layer, channels);
  torch::Tensor latent = make_latent(channels);
  EXPECT_TRUE(torch::allclose(layer->rebuild(layer(latent)), latent, 0, 1e-10));
  // Directly from parameters (frequency in cycles per unit τ: bins / 2π).
  PhaseParams p{torch::tensor({{0.2, -0.45}}, torch::kFloat64), torch::tensor({{1.5, 0.7}}, torch::kFloat64),
                torch::tensor({{2 / (2 * M_PI), 5 / (2 * M_PI)}}, torch::kFloat64),
                torch::tensor({{0.5, -0.25}}, torch::kFloat64)};
  EXPECT_TRUE(torch::allclose(PhaseLayerImpl::rebuild(p, kLength), latent, 0, 1e-12));
}

TEST(PhaseLayer, NonIntegerFrequencyLeaksButStaysBetweenBins) {
  // 2.5 cycles over the window: power spreads over neighbouring bins, the
  // estimate lands near (not at) the true frequency; documented in phase_layer.h.
  torch::Tensor tau = torch::arange(kLength, torch::kFloat64) * (2 * M_PI / kLength);
  torch::Tensor latent = torch::sin(2.5 * tau).view({1, 1, kLength});
  PhaseLayer layer(1, kLength);
  layer->to(torch::kFloat64);
  PhaseParams p = layer(latent);
  const double bins = p.frequency.item<double>() * 2 * M_PI;
  EXPECT_GT(bins, 2.0);
  EXPECT_LT(bins, 4.0);
  EXPECT_NEAR(p.amplitude.item<double>(), 1.0, 0.1);
}

TEST(PhaseLayer, ShiftRangeAndManifold) {
  torch::manual_seed(4);
  PhaseLayer layer(6, kLength);
  PhaseParams p = layer(torch::randn({5, 6, kLength}));
  EXPECT_TRUE((p.shift >= -0.5).all().item<bool>());
  EXPECT_TRUE((p.shift < 0.5).all().item<bool>());
  EXPECT_TRUE((p.amplitude >= 0).all().item<bool>());
  torch::Tensor m = PhaseLayerImpl::manifold(p);
  EXPECT_EQ(m.sizes(), torch::IntArrayRef({5, 12}));
  EXPECT_NEAR(m[0][0].item<double>(), (p.amplitude[0][0] * torch::sin(2 * M_PI * p.shift[0][0])).item<double>(), 1e-6);
  EXPECT_NEAR(m[0][1].item<double>(), (p.amplitude[0][0] * torch::cos(2 * M_PI * p.shift[0][0])).item<double>(), 1e-6);
}

TEST(PhaseLayer, GradientMatchesFiniteDifferences) {
  torch::manual_seed(5);
  PhaseLayer layer(2, 8);
  layer->to(torch::kFloat64);
  funphase::testing::expect_gradient_matches(
      [&](const torch::Tensor& x) {
        PhaseParams p = layer(x);
        return torch::cat({p.shift, p.amplitude, p.frequency, p.offset, layer->rebuild(p).flatten(1)}, 1);
      },
      torch::randn({1, 2, 8}), 1e-6, 1e-6);
}
