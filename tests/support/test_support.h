// Helpers shared by the torch-linked test suites: finite-difference gradient
// checks and parameter comparison, beside test_paths.h's data paths.
#pragma once

#include <functional>

#include <gtest/gtest.h>
#include <torch/torch.h>

#include "support/test_paths.h"

namespace funphase::testing {

// Compares the autograd gradient of sum(f(x) * w) (w a fixed random weight)
// against central finite differences in float64. Returns the largest
// absolute difference; EXPECTs it below `tolerance`.
inline double expect_gradient_matches(const std::function<torch::Tensor(const torch::Tensor&)>& f,
                                      torch::Tensor x, double eps = 1e-6, double tolerance = 1e-5) {
  x = x.to(torch::kFloat64).detach().clone().requires_grad_(true);
  torch::manual_seed(1234);
  torch::Tensor probe = f(x);
  torch::Tensor w = torch::randn_like(probe);
  torch::Tensor loss = (probe * w).sum();
  torch::Tensor analytic = torch::autograd::grad({loss}, {x})[0].detach();
  torch::Tensor flat = x.detach().clone().reshape({-1});
  torch::Tensor numeric = torch::zeros_like(flat);
  for (int64_t i = 0; i < flat.numel(); ++i) {
    double orig = flat[i].item<double>();
    flat[i] = orig + eps;
    double plus = (f(flat.view(x.sizes())) * w).sum().item<double>();
    flat[i] = orig - eps;
    double minus = (f(flat.view(x.sizes())) * w).sum().item<double>();
    flat[i] = orig;
    numeric[i] = (plus - minus) / (2 * eps);
  }
  double worst = (analytic.reshape({-1}) - numeric).abs().max().item<double>();
  EXPECT_LT(worst, tolerance) << "analytic and finite-difference gradients differ";
  return worst;
}

// Expects `a` and `b` (modules of one architecture) to hold the same
// parameters, within float32 round-off.
inline void expect_same_parameters(torch::nn::Module& a, torch::nn::Module& b) {
  auto pa = a.parameters(), pb = b.parameters();
  ASSERT_EQ(pa.size(), pb.size());
  for (size_t i = 0; i < pa.size(); ++i) EXPECT_TRUE(torch::allclose(pa[i], pb[i], 1e-6, 1e-7)) << "parameter " << i;
}

}  // namespace funphase::testing
