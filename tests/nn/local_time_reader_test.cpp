#include "funphase/nn/local_time_reader.h"

#include <cmath>
#include <string>

#include <gtest/gtest.h>
#include <torch/torch.h>

namespace funphase::nn {
namespace {

// A reader whose key, value and output maps are the identity: the output is
// then the heads' weighted frames themselves.
LocalTimeReader identity_reader(int64_t dim, int64_t heads, double width) {
  LocalTimeReader reader(dim, heads, dim, width);
  torch::NoGradGuard no_grad;
  for (auto& p : reader->named_parameters()) {
    const std::string& name = p.key();
    if (name.size() > 7 && name.compare(name.size() - 7, 7, ".weight") == 0) p.value().copy_(torch::eye(dim));
    if (name.size() > 5 && name.compare(name.size() - 5, 5, ".bias") == 0) p.value().zero_();
  }
  return reader;
}

TEST(LocalTimeReader, StartsAsAGaussianSmoothingOfTheFramesAroundEachSample) {
  // Query zero at first: weight of frame t for sample τ is exp(−(t−τ)²/2σ²),
  // normalised over the frames. One head, σ = 0.1 s, frames every 0.05 s.
  auto reader = identity_reader(2, 1, 0.1);
  torch::Tensor frames = torch::tensor({{1.0f, 0.0f}, {0.0f, 1.0f}, {2.0f, 0.0f}, {0.0f, 3.0f}}).unsqueeze(0);
  torch::Tensor times = torch::tensor({0.0f, 0.05f, 0.1f, 0.15f}).unsqueeze(0);
  torch::Tensor samples = torch::tensor({0.05f, 0.12f});
  torch::NoGradGuard no_grad;
  torch::Tensor out = reader(frames, times, samples);  // [1,2,2]
  ASSERT_EQ(out.sizes(), torch::IntArrayRef({1, 2, 2}));
  for (int n = 0; n < 2; ++n) {
    const double tau = samples[n].item<double>();
    double total = 0, first = 0, second = 0;
    for (int t = 0; t < 4; ++t) {
      const double gap = times[0][t].item<double>() - tau;
      const double w = std::exp(-gap * gap / (2 * 0.1 * 0.1));
      total += w;
      first += w * frames[0][t][0].item<double>();
      second += w * frames[0][t][1].item<double>();
    }
    EXPECT_NEAR(out[0][n][0].item<double>(), first / total, 1e-6) << "sample " << n;
    EXPECT_NEAR(out[0][n][1].item<double>(), second / total, 1e-6) << "sample " << n;
  }
}

TEST(LocalTimeReader, OnlyTimeDifferencesPlaceAFrame) {
  // Moving every frame and every sample by the same Δ changes nothing, for
  // any weights (trained queries included) and irregular frame times.
  torch::manual_seed(5);
  LocalTimeReader reader(8, 2, 3, 0.05);
  {
    torch::NoGradGuard no_grad;
    reader->query.normal_();
    reader->log_width.add_(torch::tensor({0.3f, -0.2f}));
  }
  torch::Tensor frames = torch::randn({2, 9, 8});
  torch::Tensor times = std::get<0>(torch::rand({2, 9}).sort(1)) * 0.5;
  torch::Tensor samples = torch::linspace(0, 0.5, 6);
  torch::NoGradGuard no_grad;
  torch::Tensor base = reader(frames, times, samples);
  torch::Tensor moved = reader(frames, times + 1.75, samples + 1.75);
  EXPECT_TRUE(torch::allclose(base, moved, 1e-4, 1e-5)) << (base - moved).abs().max().item<double>();
  // And the time term matters: another sample grid reads something else.
  EXPECT_FALSE(torch::allclose(base, reader(frames, times, samples + 0.1), 1e-3, 1e-3));
}

TEST(LocalTimeReader, WidthsAndQueriesLearn) {
  torch::manual_seed(2);
  LocalTimeReader reader(4, 2, 2, 0.1);
  EXPECT_TRUE(torch::allclose(reader->widths(), torch::tensor({0.1f, 0.2f})));
  EXPECT_EQ(reader->query.abs().sum().item<double>(), 0.0);
  // With the query at zero the keys get no gradient (they only enter through
  // q·k); a query that has moved, as after the first step, passes it on.
  {
    torch::NoGradGuard no_grad;
    reader->query.normal_();
  }
  torch::Tensor frames = torch::randn({3, 7, 4});
  torch::Tensor times = torch::arange(7, torch::kFloat).unsqueeze(0).expand({3, 7}) * 0.05;
  reader(frames, times, torch::linspace(0, 0.3, 4)).pow(2).sum().backward();
  for (const auto& p : reader->named_parameters()) {
    ASSERT_TRUE(p.value().grad().defined()) << p.key();
    EXPECT_GT(p.value().grad().abs().sum().item<double>(), 0.0) << p.key();
  }
}

}  // namespace
}  // namespace funphase::nn
