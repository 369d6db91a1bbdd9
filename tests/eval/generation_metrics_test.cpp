// Generation metrics on known answers: FID, matrix square root, accuracy,
// diversity, mean ± std.
#include <cmath>

#include <gtest/gtest.h>
#include <torch/torch.h>

#include "funphase/core/error.h"
#include "funphase/eval/generation_metrics.h"

namespace funphase::eval {
namespace {

TEST(GenerationMetrics, SqrtmSquaresBack) {
  torch::manual_seed(3);
  torch::Tensor a = torch::randn({6, 6}, torch::kFloat64);
  torch::Tensor spd = a.mm(a.t()) + 0.1 * torch::eye(6, torch::kFloat64);
  torch::Tensor root = sqrtm_psd(spd);
  EXPECT_LT((root.mm(root) - spd).abs().max().item<double>(), 1e-10);
  EXPECT_LT((root - root.t()).abs().max().item<double>(), 1e-12);
  // diag(4, 9) -> diag(2, 3).
  torch::Tensor d = sqrtm_psd(torch::diag(torch::tensor({4.0, 9.0}, torch::kFloat64)));
  EXPECT_NEAR(d[0][0].item<double>(), 2.0, 1e-12);
  EXPECT_NEAR(d[1][1].item<double>(), 3.0, 1e-12);
}

TEST(GenerationMetrics, TraceSqrtProductHandComputed2x2) {
  // For 2x2 M with eigenvalues l1, l2: Tr sqrt(M) = sqrt(tr M + 2 sqrt(det M)).
  // A = [[2,1],[1,2]], B = diag(1,3): AB = [[2,3],[1,6]], tr 8, det 9 -> sqrt(14).
  torch::Tensor a = torch::tensor({{2.0, 1.0}, {1.0, 2.0}}, torch::kFloat64);
  torch::Tensor b = torch::tensor({{1.0, 0.0}, {0.0, 3.0}}, torch::kFloat64);
  EXPECT_NEAR(trace_sqrt_product(a, b), std::sqrt(14.0), 1e-12);
  EXPECT_NEAR(trace_sqrt_product(b, a), std::sqrt(14.0), 1e-12);
  FeatureStatistics s1{torch::tensor({0.0, 0.0}, torch::kFloat64), a, 10};
  FeatureStatistics s2{torch::tensor({1.0, 2.0}, torch::kFloat64), b, 10};
  // |mu|^2 = 5; Tr A + Tr B = 8; FID = 13 - 2 sqrt(14).
  EXPECT_NEAR(frechet_distance(s1, s2), 13.0 - 2.0 * std::sqrt(14.0), 1e-12);
  // Commuting (diagonal) covariances: sum (sqrt a - sqrt b)^2.
  FeatureStatistics d1{torch::zeros({3}, torch::kFloat64), torch::diag(torch::tensor({1.0, 4.0, 9.0}, torch::kFloat64)), 10};
  FeatureStatistics d2{torch::zeros({3}, torch::kFloat64), torch::diag(torch::tensor({4.0, 4.0, 1.0}, torch::kFloat64)), 10};
  EXPECT_NEAR(frechet_distance(d1, d2), 1.0 + 0.0 + 4.0, 1e-12);
}

TEST(GenerationMetrics, FidOfIdenticalSetsIsZero) {
  torch::manual_seed(5);
  torch::Tensor x = torch::randn({300, 16}) * 3.0 + 1.0;
  auto v = fid(x, x);
  EXPECT_NEAR(v.fid, 0.0, 1e-8);
  EXPECT_EQ(v.count, 300);
  // A permutation of the same set: the same statistics.
  EXPECT_NEAR(fid(x.flip(0), x).fid, 0.0, 1e-8);
}

TEST(GenerationMetrics, FidOfShiftedGaussiansIsTheSquaredShift) {
  // Same covariance (identity), means 0 and d with |d|^2 = 4 + 1 = 5: FID -> 5
  // up to sampling error of order D / sqrt(N).
  torch::manual_seed(7);
  const int64_t n = 40000, dim = 4;
  torch::Tensor a = torch::randn({n, dim}, torch::kFloat64);
  torch::Tensor shift = torch::tensor({2.0, 1.0, 0.0, 0.0}, torch::kFloat64);
  torch::Tensor b = torch::randn({n, dim}, torch::kFloat64) + shift;
  auto v = fid(a, b);
  EXPECT_NEAR(v.fid, 5.0, 0.08);
  EXPECT_NEAR(v.fid_per_feature, v.fid / dim, 1e-12);
  // Scaling the spread by 2 in every dimension adds sum (1 - 2)^2 = D.
  torch::Tensor c = torch::randn({n, dim}, torch::kFloat64) * 2.0;
  EXPECT_NEAR(fid(a, c).fid, 4.0, 0.12);
}

TEST(GenerationMetrics, BadInputsThrow) {
  EXPECT_THROW(feature_statistics(torch::zeros({1, 3})), Error);
  EXPECT_THROW(fid(torch::zeros({4, 3}), torch::zeros({4, 2})), Error);
  torch::Tensor nan = torch::zeros({4, 3});
  nan[1][1] = std::nan("");
  EXPECT_THROW(feature_statistics(nan), Error);
}

TEST(GenerationMetrics, StyleAccuracy) {
  torch::Tensor logits = torch::tensor({{2.0, 1.0, 0.0}, {0.0, 3.0, 1.0}, {0.0, 0.0, 1.0}, {5.0, 0.0, 0.0}});
  torch::Tensor labels = torch::tensor({0, 1, 0, 0}, torch::kInt64);
  EXPECT_DOUBLE_EQ(style_accuracy(logits, labels), 0.75);
  EXPECT_TRUE(std::isnan(style_accuracy(torch::zeros({0, 3}), torch::zeros({0}, torch::kInt64))));
}

TEST(GenerationMetrics, DiversityHandComputed) {
  // Two samples whose joints differ by (3, 4, 0) everywhere: distance 5.
  torch::Tensor x = torch::zeros({2, 5, 3, 3}, torch::kFloat64);
  x[1].select(-1, 0).fill_(3.0);
  x[1].select(-1, 1).fill_(4.0);
  auto [sum, pairs] = diversity_sums(x);
  EXPECT_DOUBLE_EQ(pairs, 1.0);
  EXPECT_NEAR(sum, 5.0, 1e-12);
  // Three samples on a line at 0, 1 and 3 cm: pairs 1, 3, 2 -> mean 2.
  torch::Tensor y = torch::zeros({3, 2, 1, 3}, torch::kFloat64);
  y[1].select(-1, 2).fill_(1.0);
  y[2].select(-1, 2).fill_(3.0);
  EXPECT_NEAR(diversity({y}), 2.0, 1e-12);
  // Conditions count equally; a condition with one sample is skipped.
  EXPECT_NEAR(diversity({x, y, torch::zeros({1, 2, 1, 3})}), 3.5, 1e-12);
  // Identical samples have no diversity.
  EXPECT_NEAR(diversity({torch::ones({4, 2, 2, 3})}), 0.0, 1e-12);
  EXPECT_TRUE(std::isnan(diversity({})));
}

TEST(GenerationMetrics, MeanStd) {
  auto m = mean_std({1.0, 2.0, 3.0, 4.0});
  EXPECT_DOUBLE_EQ(m.mean, 2.5);
  EXPECT_NEAR(m.std, std::sqrt(5.0 / 3.0), 1e-12);
  EXPECT_EQ(m.count, 4);
  EXPECT_DOUBLE_EQ(mean_std({7.0}).std, 0.0);
}

}  // namespace
}  // namespace funphase::eval
