#include "funphase/nn/graph_encoding.h"

#include <cmath>
#include <utility>
#include <vector>

#include <gtest/gtest.h>
#include <torch/torch.h>

#include "funphase/core/error.h"

using namespace funphase;
using namespace funphase::nn;

namespace {

torch::Tensor from_edges(int64_t joints, const std::vector<std::pair<int, int>>& edges,
                         torch::Dtype dtype = torch::kFloat64) {
  torch::Tensor a = torch::zeros({joints, joints}, dtype);
  for (auto [i, j] : edges) {
    a[i][j] = 1;
    a[j][i] = 1;
  }
  return a;
}

// Skeleton given by a parent array (-1 = root), built row by row.
torch::Tensor from_parents(const std::vector<int>& parents) {
  const int64_t n = static_cast<int64_t>(parents.size());
  torch::Tensor a = torch::zeros({n, n}, torch::kFloat32);
  for (int64_t j = 0; j < n; ++j) {
    if (parents[j] >= 0) {
      a[j][parents[j]] = 1.0f;
      a[parents[j]][j] = 1.0f;
    }
  }
  return a;
}

// The hand-derived sign rule: largest |entry| positive, ties to the lowest index.
torch::Tensor with_sign_rule(torch::Tensor v) {
  v = v / v.norm();
  double largest = v.abs().max().item<double>();
  for (int64_t i = 0; i < v.size(0); ++i) {
    if (std::abs(v[i].item<double>()) >= largest - 1e-9) return v[i].item<double>() < 0 ? -v : v;
  }
  return v;
}

}  // namespace

TEST(LaplacianEncoding, RejectsBadAdjacency) {
  { EXPECT_THROW(laplacian_encoding(torch::zeros({3, 2}), 2), Error); }
  { EXPECT_THROW(laplacian_encoding(torch::zeros({3}), 2), Error); }
  {
    torch::Tensor a = from_edges(3, {{0, 1}});
    a[0][2] = 1;  // not symmetric
    EXPECT_THROW(laplacian_encoding(a, 2), Error);
  }
  {
    torch::Tensor a = from_edges(3, {{0, 1}, {1, 2}});
    a[0][1] = -1;
    a[1][0] = -1;
    EXPECT_THROW(laplacian_encoding(a, 2), Error);
  }
  { EXPECT_THROW(laplacian_encoding(from_edges(3, {{0, 1}}), -1), Error); }
}

TEST(LaplacianEncoding, PathGraphMatchesClosedForm) {
  // Path of n nodes: L_sym has eigenvalues 1 - cos(pi k/(n-1)) and
  // eigenvectors D^1/2 cos(pi k i/(n-1)) (derived from D^-1 A on a path).
  const int64_t n = 5;
  torch::Tensor a = from_edges(n, {{0, 1}, {1, 2}, {2, 3}, {3, 4}});
  torch::Tensor code = laplacian_encoding(a, 6);
  ASSERT_EQ(code.sizes(), torch::IntArrayRef({n, 6}));
  EXPECT_EQ(code.scalar_type(), torch::kFloat64);
  torch::Tensor degree_sqrt = a.sum(1).sqrt();
  for (int64_t k = 1; k < n; ++k) {
    torch::Tensor i = torch::arange(n, torch::kFloat64);
    torch::Tensor expected = with_sign_rule(degree_sqrt * torch::cos(M_PI * k * i / (n - 1)));
    EXPECT_TRUE(torch::allclose(code.select(1, k - 1), expected, 0, 1e-12)) << "eigenvector " << k << "\n"
                                                                           << code.select(1, k - 1) << expected;
  }
  // Columns past J-1 are zero padding.
  EXPECT_EQ(code.slice(1, n - 1).abs().max().item<double>(), 0.0);
}

TEST(LaplacianEncoding, StarGraphCanonicalEigenspace) {
  // Star: centre 0, leaves 1..3. Eigenvalues 0, 1, 1, 2. The canonical basis of
  // the repeated eigenvalue 1 (projected e_1, then e_2 orthogonalised):
  //   (0, 2, -1, -1)/sqrt(6), (0, 0, 1, -1)/sqrt(2); eigenvalue 2: (sqrt3, -1, -1, -1)/sqrt(6).
  torch::Tensor code = laplacian_encoding(from_edges(4, {{0, 1}, {0, 2}, {0, 3}}), 3);
  torch::Tensor expected = torch::tensor({{0.0, 0.0, std::sqrt(3.0)}, {2.0, 0.0, -1.0}, {-1.0, 1.0, -1.0},
                                          {-1.0, -1.0, -1.0}},
                                         torch::kFloat64);
  expected.select(1, 0).div_(std::sqrt(6.0));
  expected.select(1, 1).div_(std::sqrt(2.0));
  expected.select(1, 2).div_(std::sqrt(6.0));
  EXPECT_TRUE(torch::allclose(code, expected, 0, 1e-12)) << code;
}

TEST(LaplacianEncoding, ALargeStarsEigenspaceIsCanonicalAndOrthonormal) {
  // 400 leaves: eigenvalue 1 with multiplicity 399. Its first canonical
  // direction is e_1 projected onto the eigenspace (zero on the hub, leaves
  // summing to zero): (e_1 - mean over leaves) normalised. The basis must not
  // depend on how LAPACK rotated the eigenspace.
  const int64_t leaves = 400, n = leaves + 1;
  std::vector<std::pair<int, int>> edges;
  for (int j = 1; j < static_cast<int>(n); ++j) edges.push_back({0, j});
  torch::Tensor laplacian = normalized_laplacian(from_edges(n, edges));
  auto [values, vectors] = torch::linalg_eigh(laplacian);
  torch::Tensor basis = canonical_eigenbasis(values, vectors);
  torch::Tensor first = torch::full({n}, -1.0 / leaves, torch::kFloat64);
  first[0] = 0.0;
  first[1] += 1.0;
  first /= first.norm();
  EXPECT_TRUE(torch::allclose(basis.select(1, 1), first, 0, 1e-10));
  EXPECT_TRUE(torch::allclose(basis.t().matmul(basis), torch::eye(n, torch::kFloat64), 0, 1e-10));
  EXPECT_TRUE(torch::allclose(laplacian.matmul(basis), basis * values.unsqueeze(0), 0, 1e-10));
  // A random rotation within the eigenspace (columns 1..399) changes nothing.
  torch::manual_seed(4);
  torch::Tensor rotation = std::get<0>(torch::linalg_qr(torch::randn({leaves - 1, leaves - 1}, torch::kFloat64)));
  torch::Tensor rotated = vectors.clone();
  rotated.slice(1, 1, leaves).copy_(vectors.slice(1, 1, leaves).matmul(rotation));
  EXPECT_TRUE(torch::allclose(canonical_eigenbasis(values, rotated), basis, 0, 1e-9));
}

TEST(LaplacianEncoding, CanonicalBasisIgnoresEigenspaceRotation) {
  // A symmetric "quadruped": spine 0-1-2, legs 3,4 on 0 and 5,6 on 2, tail 7 on 0.
  torch::Tensor a = from_parents({-1, 0, 1, 0, 0, 2, 2, 0});
  torch::Tensor laplacian = normalized_laplacian(a);
  auto [values, vectors] = torch::linalg_eigh(laplacian);
  // Find a repeated eigenvalue and rotate its eigenspace arbitrarily.
  int64_t start = -1;
  for (int64_t k = 0; k + 1 < values.size(0); ++k) {
    if (values[k + 1].item<double>() - values[k].item<double>() < 1e-9) {
      start = k;
      break;
    }
  }
  ASSERT_GE(start, 0) << "test skeleton should have a repeated eigenvalue: " << values;
  const double angle = 0.7;
  torch::Tensor rotated = vectors.clone();
  torch::Tensor u = vectors.select(1, start), w = vectors.select(1, start + 1);
  rotated.select(1, start).copy_(std::cos(angle) * u + std::sin(angle) * w);
  rotated.select(1, start + 1).copy_(-std::sin(angle) * u + std::cos(angle) * w);
  torch::Tensor flipped = vectors.neg();
  torch::Tensor reference = canonical_eigenbasis(values, vectors);
  EXPECT_TRUE(torch::allclose(canonical_eigenbasis(values, rotated), reference, 0, 1e-12));
  EXPECT_TRUE(torch::allclose(canonical_eigenbasis(values, flipped), reference, 0, 1e-12));
  // Still an orthonormal eigenbasis of L.
  EXPECT_TRUE(torch::allclose(reference.t().matmul(reference), torch::eye(8, torch::kFloat64), 0, 1e-12));
  EXPECT_TRUE(torch::allclose(laplacian.matmul(reference), reference * values.unsqueeze(0), 0, 1e-12));
}

TEST(LaplacianEncoding, EquivalentConstructionsGiveSameCode) {
  // Same symmetric skeleton from a parent array (float32, row order) and from an
  // edge list in another order (float64, weight 2: L_sym is scale invariant).
  torch::Tensor by_parents = from_parents({-1, 0, 1, 0, 0, 2, 2, 0});
  torch::Tensor by_edges = 2.0 * from_edges(8, {{6, 2}, {0, 7}, {2, 1}, {4, 0}, {5, 2}, {1, 0}, {0, 3}});
  torch::Tensor first = laplacian_encoding(by_parents, 6);
  torch::Tensor second = laplacian_encoding(by_edges, 6);
  EXPECT_TRUE(torch::allclose(first, second, 0, 1e-12)) << first << second;
  EXPECT_TRUE(torch::equal(first, laplacian_encoding(by_parents, 6)));  // rebuild: bit-identical
}

TEST(HeatDiffusionEncoding, RejectsBadInput) {
  torch::Tensor a = from_edges(3, {{0, 1}, {1, 2}});
  { EXPECT_THROW(heat_diffusion_encoding(a, {-1.0}, 2, 0), Error); }
  { EXPECT_THROW(heat_diffusion_encoding(a, {1.0}, 0, 0), Error); }
  { EXPECT_THROW(heat_diffusion_encoding(torch::zeros({300, 300}), {1.0}, 1, 0), Error); }
}

TEST(HeatDiffusionEncoding, SeedDefinesTheCode) {
  torch::Tensor a = from_parents({-1, 0, 1, 0, 0, 2, 2, 0});
  torch::Tensor first = heat_diffusion_encoding(a, {0.5, 2.0}, 3, 42);
  ASSERT_EQ(first.sizes(), torch::IntArrayRef({8, 6}));
  EXPECT_TRUE(torch::equal(first, heat_diffusion_encoding(a, {0.5, 2.0}, 3, 42)));
  EXPECT_GT((first - heat_diffusion_encoding(a, {0.5, 2.0}, 3, 43)).abs().max().item<double>(), 1e-3);
  // Time-major layout: column block i is e^{-t_i L} r.
  torch::Tensor r = heat_probes(8, 3, 42);
  torch::Tensor heat = torch::matrix_exp(-2.0 * normalized_laplacian(a));
  EXPECT_TRUE(torch::allclose(first.slice(1, 3, 6), heat.matmul(r), 0, 1e-10));
  // t = 0 returns the probes themselves.
  EXPECT_TRUE(torch::allclose(heat_diffusion_encoding(a, {0.0}, 3, 42), r, 0, 1e-12));
}

TEST(HeatDiffusionEncoding, ProbesAreSharedAcrossSkeletonSizes) {
  torch::Tensor small = heat_probes(5, 4, 7), large = heat_probes(20, 4, 7);
  EXPECT_TRUE(torch::equal(small, large.slice(0, 0, 5)));
  // Roughly standard normal.
  torch::Tensor many = heat_probes(kHeatProbeJoints, 64, 1);
  EXPECT_NEAR(many.mean().item<double>(), 0.0, 0.02);
  EXPECT_NEAR(many.std().item<double>(), 1.0, 0.02);
}
