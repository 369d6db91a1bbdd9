#include <cmath>

#include <gtest/gtest.h>
#include <torch/torch.h>

#include "funphase/motion/rotation.h"
#include "motion_test_util.h"
#include "support/test_support.h"

using namespace funphase;
using namespace funphase::motion;

using motion_test::f64;
using motion_test::kPi;

namespace {

// Quaternion for `angle` about the unit `axis`.
torch::Tensor axis_quat(double angle, double x, double y, double z) {
  const double s = std::sin(angle / 2);
  return f64({std::cos(angle / 2), s * x, s * y, s * z}, {4});
}

torch::Tensor random_quats(int64_t n, uint64_t seed) {
  torch::manual_seed(seed);
  return quat_normalize(torch::randn({n, 4}, torch::kFloat64));
}

}  // namespace

TEST(Quaternion, KnownMatrix) {
  torch::Tensor m = quat_to_matrix(axis_quat(kPi / 2, 0, 0, 1));
  torch::Tensor expected = f64({0, -1, 0, 1, 0, 0, 0, 0, 1}, {3, 3});
  EXPECT_TRUE(torch::allclose(m, expected, 1e-12, 1e-12)) << m;
  EXPECT_TRUE(torch::allclose(quat_to_matrix(f64({1, 0, 0, 0}, {4})), torch::eye(3, torch::kFloat64)));
}

TEST(Quaternion, MatrixRoundTripIncludingEveryBranch) {
  torch::Tensor q = random_quats(500, 1);
  // Rotations near pi about each axis exercise the x, y and z branches.
  torch::Tensor special = torch::stack({axis_quat(kPi, 1, 0, 0), axis_quat(kPi, 0, 1, 0), axis_quat(kPi, 0, 0, 1),
                                        axis_quat(kPi - 1e-3, 0, 0.6, 0.8), f64({1, 0, 0, 0}, {4})});
  q = torch::cat({q, special});
  torch::Tensor canonical = q * torch::where(q.select(-1, 0) < 0, -1.0, 1.0).unsqueeze(-1);
  torch::Tensor back = matrix_to_quat(quat_to_matrix(q));
  EXPECT_TRUE((back.select(-1, 0) >= 0).all().item<bool>());
  // At w = 0 both signs are valid; compare the rotations there.
  EXPECT_TRUE(torch::allclose(quat_to_matrix(back), quat_to_matrix(q), 1e-12, 1e-12));
  torch::Tensor generic = back.narrow(0, 0, 500);
  EXPECT_TRUE(torch::allclose(generic, canonical.narrow(0, 0, 500), 1e-10, 1e-10));
  torch::Tensor again = quat_to_matrix(matrix_to_quat(quat_to_matrix(q)));
  EXPECT_TRUE(torch::allclose(again, quat_to_matrix(q), 1e-12, 1e-12));
}

TEST(Quaternion, MatrixToQuatGradientIsFinite) {
  for (const auto& q : {axis_quat(kPi, 0, 1, 0), f64({1, 0, 0, 0}, {4}), axis_quat(0.7, 0.6, 0, 0.8)}) {
    torch::Tensor m = quat_to_matrix(q).requires_grad_(true);
    matrix_to_quat(m).sum().backward();
    EXPECT_TRUE(torch::isfinite(m.grad()).all().item<bool>());
  }
  funphase::testing::expect_gradient_matches(matrix_to_quat, quat_to_matrix(random_quats(3, 4)));
}

TEST(Quaternion, MultiplyComposesLikeMatrices) {
  torch::Tensor a = random_quats(20, 2);
  torch::Tensor b = random_quats(20, 3);
  EXPECT_TRUE(torch::allclose(quat_to_matrix(quat_multiply(a, b)),
                              torch::matmul(quat_to_matrix(a), quat_to_matrix(b)), 1e-12, 1e-12));
  // q * conj(q) = identity.
  torch::Tensor id = quat_multiply(a, quat_conjugate(a));
  EXPECT_TRUE(torch::allclose(id, f64({1, 0, 0, 0}, {4}).expand({20, 4}), 1e-12, 1e-12));
  // Broadcasting a single quaternion against a batch.
  EXPECT_EQ(quat_multiply(a[0], b).sizes(), (std::vector<int64_t>{20, 4}));
}

TEST(Quaternion, RotateMatchesMatrixAndBroadcasts) {
  torch::Tensor q = random_quats(10, 5);
  torch::manual_seed(6);
  torch::Tensor v = torch::randn({10, 3}, torch::kFloat64);
  torch::Tensor expected = torch::matmul(quat_to_matrix(q), v.unsqueeze(-1)).squeeze(-1);
  EXPECT_TRUE(torch::allclose(quat_rotate(q, v), expected, 1e-12, 1e-12));
  torch::Tensor y = quat_rotate(axis_quat(kPi / 2, 0, 0, 1), f64({1, 0, 0}, {3}));
  EXPECT_TRUE(torch::allclose(y, f64({0, 1, 0}, {3}), 1e-12, 1e-12));
  // One vector rotated by every quaternion: [10, 4] x [3] -> [10, 3].
  EXPECT_EQ(quat_rotate(q, f64({1, 2, 3}, {3})).sizes(), (std::vector<int64_t>{10, 3}));
}

TEST(Quaternion, NormalizeAndDtype) {
  torch::Tensor q = torch::tensor({2.0f, 0.0f, 0.0f, 0.0f});
  EXPECT_TRUE(torch::allclose(quat_normalize(q), torch::tensor({1.0f, 0.0f, 0.0f, 0.0f})));
  EXPECT_EQ(quat_to_matrix(q).scalar_type(), torch::kFloat32);
  EXPECT_EQ(matrix_to_quat(torch::eye(3)).scalar_type(), torch::kFloat32);
  EXPECT_TRUE(torch::isfinite(quat_normalize(torch::zeros({4}))).all().item<bool>());
}

TEST(Slerp, MidpointOfIdentityAndQuarterTurnIsEighthTurn) {
  torch::Tensor id = f64({1, 0, 0, 0}, {4});
  torch::Tensor quarter = axis_quat(kPi / 2, 0, 0, 1);
  torch::Tensor mid = quat_slerp(id, quarter, torch::tensor(0.5, torch::kFloat64));
  EXPECT_TRUE(torch::allclose(mid, axis_quat(kPi / 4, 0, 0, 1), 1e-12, 1e-12)) << mid;
  // Constant angular speed: t = 0.25 is a sixteenth turn.
  torch::Tensor quarter_way = quat_slerp(id, quarter, torch::tensor(0.25, torch::kFloat64));
  EXPECT_TRUE(torch::allclose(quarter_way, axis_quat(kPi / 8, 0, 0, 1), 1e-12, 1e-12));
}

TEST(Slerp, EndpointsAndShapes) {
  torch::Tensor q0 = random_quats(8, 7);
  torch::Tensor q1 = random_quats(8, 8);
  torch::Tensor zero = torch::zeros({8}, torch::kFloat64);
  torch::Tensor start = quat_slerp(q0, q1, zero);
  EXPECT_TRUE(torch::allclose(start, q0, 1e-12, 1e-12));
  torch::Tensor end = quat_slerp(q0, q1, torch::ones({8, 1}, torch::kFloat64));
  // ±q1: compare rotations.
  EXPECT_TRUE(torch::allclose(quat_to_matrix(end), quat_to_matrix(q1), 1e-12, 1e-12));
  EXPECT_TRUE(torch::allclose(end.abs(), q1.abs(), 1e-12, 1e-12));
  // Unit norm throughout.
  torch::Tensor t = torch::linspace(0, 1, 8, torch::kFloat64);
  EXPECT_TRUE(torch::allclose(quat_slerp(q0, q1, t).norm(2, -1), torch::ones({8}, torch::kFloat64), 1e-12, 1e-12));
}

TEST(Slerp, TakesTheShortWay) {
  torch::Tensor id = f64({1, 0, 0, 0}, {4});
  // -q for a quarter turn about Z: the same rotation with negative dot.
  torch::Tensor far = -axis_quat(kPi / 2, 0, 0, 1);
  torch::Tensor mid = quat_slerp(id, far, torch::tensor(0.5, torch::kFloat64));
  EXPECT_TRUE(torch::allclose(mid, axis_quat(kPi / 4, 0, 0, 1), 1e-12, 1e-12)) << mid;
}

TEST(Slerp, NearlyEqualInputsFallBackToFiniteLerp) {
  torch::Tensor q = axis_quat(0.3, 1, 0, 0);
  torch::Tensor close = axis_quat(0.3 + 1e-9, 1, 0, 0);
  for (const auto& other : {q, close}) {
    torch::Tensor a = q.clone().requires_grad_(true);
    torch::Tensor out = quat_slerp(a, other, torch::tensor(0.3, torch::kFloat64));
    EXPECT_TRUE(torch::allclose(out, q, 1e-8, 1e-8));
    out.sum().backward();
    EXPECT_TRUE(torch::isfinite(a.grad()).all().item<bool>());
  }
  torch::Tensor f = quat_slerp(q.to(torch::kFloat32), q.to(torch::kFloat32), torch::tensor(0.5f));
  EXPECT_TRUE(torch::isfinite(f).all().item<bool>());
}

TEST(Slerp, GradientMatchesFiniteDifferences) {
  torch::Tensor q1 = random_quats(3, 10);
  torch::Tensor t = f64({0.2, 0.5, 0.9}, {3});
  funphase::testing::expect_gradient_matches([&](const torch::Tensor& x) { return quat_slerp(x, q1, t); },
                                   random_quats(3, 11));
  torch::Tensor q0 = random_quats(3, 12);
  funphase::testing::expect_gradient_matches([&](const torch::Tensor& x) { return quat_slerp(q0, q1, x); }, t);
}
