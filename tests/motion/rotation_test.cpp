#include "funphase/motion/rotation.h"

#include <cmath>

#include <gtest/gtest.h>
#include <torch/torch.h>

#include "funphase/core/error.h"
#include "motion_test_util.h"
#include "support/test_support.h"

using namespace funphase;
using namespace funphase::motion;

using motion_test::f64;
using motion_test::kPi;

namespace {

const std::vector<std::string> kOrders = {"XYZ", "XZY", "YXZ", "YZX", "ZXY", "ZYX"};


// Elementary rotations written out by hand.
torch::Tensor rx(double a) {
  return f64({1, 0, 0, 0, std::cos(a), -std::sin(a), 0, std::sin(a), std::cos(a)}, {3, 3});
}
torch::Tensor ry(double a) {
  return f64({std::cos(a), 0, std::sin(a), 0, 1, 0, -std::sin(a), 0, std::cos(a)}, {3, 3});
}
torch::Tensor rz(double a) {
  return f64({std::cos(a), -std::sin(a), 0, std::sin(a), std::cos(a), 0, 0, 0, 1}, {3, 3});
}

// Random angles with the middle one inside (-80, 80) degrees: away from gimbal lock.
torch::Tensor random_angles(int64_t n) {
  torch::manual_seed(7);
  torch::Tensor a = (torch::rand({n, 3}, torch::kFloat64) * 2 - 1) * kPi * 0.95;
  a.select(1, 1).mul_(80.0 / 180.0 / 0.95);
  return a;
}

torch::Tensor random_rotations(int64_t n) {
  torch::manual_seed(11);
  return axis_angle_to_matrix(torch::randn({n, 3}, torch::kFloat64));
}

}  // namespace

TEST(EulerOrder, RejectsBadStrings) {
  for (const char* bad : {"", "XY", "XYZZ", "XXY", "xyz", "ABC", "XYW"}) {
    EXPECT_THROW(validate_euler_order(bad), Error) << bad;
    EXPECT_THROW(euler_to_matrix(torch::zeros({3}), bad), Error) << bad;
    EXPECT_THROW(matrix_to_euler(torch::eye(3), bad), Error) << bad;
  }
  for (const auto& order : kOrders) EXPECT_NO_THROW(validate_euler_order(order));
}

TEST(Euler, RzQuarterTurnMapsXToY) {
  torch::Tensor r = euler_to_matrix(f64({kPi / 2, 0, 0}, {3}), "ZXY");
  torch::Tensor y = torch::matmul(r, f64({1, 0, 0}, {3}));
  EXPECT_TRUE(torch::allclose(y, f64({0, 1, 0}, {3}), 1e-12, 1e-12)) << y;
}

TEST(Euler, BvhChannelOrderComposesLeftToRight) {
  const double a = 0.3, b = -0.7, c = 1.1;
  EXPECT_TRUE(torch::allclose(euler_to_matrix(f64({a, b, c}, {3}), "ZXY"),
                              torch::matmul(torch::matmul(rz(a), rx(b)), ry(c)), 1e-12, 1e-12));
  EXPECT_TRUE(torch::allclose(euler_to_matrix(f64({a, b, c}, {3}), "YXZ"),
                              torch::matmul(torch::matmul(ry(a), rx(b)), rz(c)), 1e-12, 1e-12));
  EXPECT_TRUE(torch::allclose(euler_to_matrix(f64({a, b, c}, {3}), "XYZ"),
                              torch::matmul(torch::matmul(rx(a), ry(b)), rz(c)), 1e-12, 1e-12));
}

TEST(Euler, RoundTripAllOrders) {
  torch::Tensor angles = random_angles(200).view({10, 20, 3});
  for (const auto& order : kOrders) {
    torch::Tensor m = euler_to_matrix(angles, order);
    EXPECT_EQ(m.sizes(), (std::vector<int64_t>{10, 20, 3, 3}));
    torch::Tensor back = matrix_to_euler(m, order);
    EXPECT_TRUE(torch::allclose(back, angles, 1e-9, 1e-9)) << order;
  }
}

TEST(Euler, GimbalLockStillReproducesTheMatrix) {
  for (const auto& order : kOrders) {
    torch::Tensor angles = f64({0.4, kPi / 2, -0.9, 1.2, -kPi / 2, 0.3}, {2, 3});
    torch::Tensor m = euler_to_matrix(angles, order);
    torch::Tensor back = matrix_to_euler(m, order);
    EXPECT_TRUE(torch::isfinite(back).all().item<bool>()) << order;
    EXPECT_NEAR(back[0][2].item<double>(), 0.0, 1e-12) << order;
    EXPECT_TRUE(torch::allclose(euler_to_matrix(back, order), m, 1e-7, 1e-7)) << order;
  }
}

TEST(Euler, PreservesDtypeAndFloat32Accuracy) {
  torch::Tensor angles = random_angles(50).to(torch::kFloat32);
  for (const auto& order : kOrders) {
    torch::Tensor m = euler_to_matrix(angles, order);
    EXPECT_EQ(m.scalar_type(), torch::kFloat32);
    torch::Tensor back = matrix_to_euler(m, order);
    EXPECT_EQ(back.scalar_type(), torch::kFloat32);
    EXPECT_LT((back - angles).abs().max().item<double>(), 1e-4) << order;
  }
}

TEST(Euler, GradientMatchesFiniteDifferences) {
  for (const auto& order : {"ZXY", "YZX"}) {
    funphase::testing::expect_gradient_matches(
        [&](const torch::Tensor& x) { return euler_to_matrix(x, order); }, random_angles(4));
  }
}

TEST(SixD, IsTheFirstTwoColumns) {
  torch::Tensor m = f64({0, 1, 2, 3, 4, 5, 6, 7, 8}, {3, 3});
  EXPECT_TRUE(torch::equal(matrix_to_6d(m), f64({0, 3, 6, 1, 4, 7}, {6})));
}

TEST(SixD, RoundTrip) {
  torch::Tensor m = random_rotations(64).view({4, 16, 3, 3});
  EXPECT_TRUE(torch::allclose(sixd_to_matrix(matrix_to_6d(m)), m, 1e-12, 1e-12));
}

TEST(SixD, GramSchmidtOfPerturbedInputIsARotation) {
  torch::manual_seed(3);
  torch::Tensor sixd = matrix_to_6d(random_rotations(32)) * 1.7 + 0.3 * torch::randn({32, 6}, torch::kFloat64);
  torch::Tensor m = sixd_to_matrix(sixd);
  torch::Tensor eye = torch::eye(3, torch::kFloat64).expand({32, 3, 3});
  EXPECT_TRUE(torch::allclose(torch::matmul(m.transpose(-1, -2), m), eye, 1e-12, 1e-12));
  EXPECT_TRUE(torch::allclose(torch::linalg_det(m), torch::ones({32}, torch::kFloat64), 1e-12, 1e-12));
  // The first column keeps the direction of the first input vector.
  torch::Tensor a1 = sixd.narrow(-1, 0, 3);
  EXPECT_TRUE(torch::allclose(m.select(-1, 0), a1 / a1.norm(2, -1, true), 1e-12, 1e-12));
}

TEST(SixD, GradientMatchesFiniteDifferences) {
  torch::manual_seed(5);
  torch::Tensor sixd = matrix_to_6d(random_rotations(3)) + 0.2 * torch::randn({3, 6}, torch::kFloat64);
  funphase::testing::expect_gradient_matches(sixd_to_matrix, sixd);
}

TEST(AxisAngle, KnownValuesAndSmallAngles) {
  torch::Tensor m = axis_angle_to_matrix(f64({0, 0, kPi / 2}, {3}));
  EXPECT_TRUE(torch::allclose(m, rz(kPi / 2), 1e-12, 1e-12));
  EXPECT_TRUE(torch::allclose(axis_angle_to_matrix(f64({0.4, 0, 0}, {3})), rx(0.4), 1e-12, 1e-12));
  EXPECT_TRUE(torch::allclose(axis_angle_to_matrix(torch::zeros({3}, torch::kFloat64)),
                              torch::eye(3, torch::kFloat64)));
  // Just below and above the Taylor switch the two formulas agree.
  torch::Tensor tiny = f64({0, 9.9e-5, 0}, {3});
  EXPECT_TRUE(torch::allclose(axis_angle_to_matrix(tiny), ry(9.9e-5), 1e-15, 1e-15));
  tiny = f64({0, 1.01e-4, 0}, {3});
  EXPECT_TRUE(torch::allclose(axis_angle_to_matrix(tiny), ry(1.01e-4), 1e-15, 1e-15));
  // Gradient at the identity is finite.
  torch::Tensor zero = torch::zeros({3}, torch::dtype(torch::kFloat64).requires_grad(true));
  axis_angle_to_matrix(zero).sum().backward();
  EXPECT_TRUE(torch::isfinite(zero.grad()).all().item<bool>());
  funphase::testing::expect_gradient_matches(axis_angle_to_matrix, f64({0.3, -0.2, 0.9, 1e-5, 2e-5, -1e-5}, {2, 3}));
}

TEST(Geodesic, KnownAngles) {
  torch::Tensor a = random_rotations(5);
  for (double angle : {0.0, 0.25, 1.0, 2.5, kPi}) {
    torch::Tensor b = torch::matmul(a, rx(angle));
    torch::Tensor d = geodesic_angle(a, b);
    EXPECT_TRUE(torch::allclose(d, torch::full({5}, angle, torch::kFloat64), 1e-7, 1e-7)) << angle << d;
  }
  // Broadcasting: one rotation against a batch.
  EXPECT_EQ(geodesic_angle(rz(0.5), a).sizes(), (std::vector<int64_t>{5}));
}

TEST(Geodesic, GradientFiniteAtZeroAndPi) {
  torch::Tensor a = random_rotations(3);
  for (double angle : {0.0, kPi}) {
    torch::Tensor sixd = matrix_to_6d(torch::matmul(a, rz(angle))).requires_grad_(true);
    torch::Tensor d = geodesic_angle(a, sixd_to_matrix(sixd));
    EXPECT_NEAR(d.mean().item<double>(), angle, 1e-7);
    d.sum().backward();
    EXPECT_TRUE(torch::isfinite(sixd.grad()).all().item<bool>()) << angle << sixd.grad();
  }
  torch::Tensor same = torch::eye(3, torch::kFloat32).requires_grad_(true);
  geodesic_angle(same, torch::eye(3)).backward();
  EXPECT_TRUE(torch::isfinite(same.grad()).all().item<bool>());
}

TEST(Geodesic, GradientMatchesFiniteDifferences) {
  torch::Tensor target = random_rotations(4);
  torch::manual_seed(9);
  torch::Tensor sixd = matrix_to_6d(random_rotations(4).flip(0)) + 0.1 * torch::randn({4, 6}, torch::kFloat64);
  funphase::testing::expect_gradient_matches(
      [&](const torch::Tensor& x) { return geodesic_angle(sixd_to_matrix(x), target); }, sixd);
}

TEST(RotationAboutY, MatchesHandWrittenMatrixAndKeepsShape) {
  torch::Tensor angles = f64({0.0, 0.5, -2.0, kPi / 2}, {2, 2});
  torch::Tensor m = rotation_about_y(angles);
  EXPECT_EQ(m.sizes(), (std::vector<int64_t>{2, 2, 3, 3}));
  EXPECT_TRUE(torch::allclose(m[0][1], ry(0.5), 1e-12, 1e-12));
  // +90 degrees about Y takes +Z to +X (right-handed).
  torch::Tensor x = torch::matmul(m[1][1], f64({0, 0, 1}, {3}));
  EXPECT_TRUE(torch::allclose(x, f64({1, 0, 0}, {3}), 1e-12, 1e-12));
  EXPECT_EQ(rotation_about_y(torch::zeros({3}, torch::kFloat32)).scalar_type(), torch::kFloat32);
}
