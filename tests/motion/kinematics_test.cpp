#include "funphase/motion/kinematics.h"

#include <cmath>

#include <gtest/gtest.h>
#include <torch/torch.h>

#include "funphase/core/error.h"
#include "funphase/motion/rotation.h"
#include "hierarchy_scan.h"
#include "motion_test_util.h"
#include "support/test_support.h"

using namespace funphase;
using namespace funphase::motion;

using motion_test::f64;
using motion_test::kPi;

namespace {

torch::Tensor rot_z(double angle) { return axis_angle_to_matrix(f64({0, 0, angle}, {3})); }

// A branching tree: 0 -> 1 -> 2, 0 -> 3 -> 4, 1 -> 5.
const std::vector<int64_t> kTree = {-1, 0, 1, 0, 3, 1};

torch::Tensor tree_offsets() {
  return f64({0, 0, 0, 0, 10, 0, 0, 8, 2, 5, 0, 0, 0, -20, 1, -3, 4, 0}, {6, 3});
}

// The textbook per-joint recursion, as an independent reference.
FkResult naive_fk(const torch::Tensor& local, const torch::Tensor& root, const torch::Tensor& offsets,
                  const std::vector<int64_t>& parents) {
  std::vector<torch::Tensor> g, p;
  for (size_t j = 0; j < parents.size(); ++j) {
    torch::Tensor l = local.select(-3, static_cast<int64_t>(j));
    if (parents[j] < 0) {
      g.push_back(l);
      p.push_back(root);
    } else {
      const auto& gp = g[static_cast<size_t>(parents[j])];
      torch::Tensor off = offsets.select(-2, static_cast<int64_t>(j)).unsqueeze(-1);
      p.push_back(p[static_cast<size_t>(parents[j])] + torch::matmul(gp, off).squeeze(-1));
      g.push_back(torch::matmul(gp, l));
    }
  }
  return {torch::stack(p, -2), torch::stack(g, -3)};
}

}  // namespace

TEST(ForwardKinematics, RejectsBadParents) {
  torch::Tensor local = torch::eye(3).expand({3, 3, 3});
  torch::Tensor off = torch::zeros({3, 3});
  EXPECT_THROW(forward_kinematics(local, torch::zeros({3}), off, {0, 0, 1}), Error);
  EXPECT_THROW(forward_kinematics(local, torch::zeros({3}), off, {-1, 2, 1}), Error);
  EXPECT_THROW(forward_kinematics(local, torch::zeros({3}), off, {-1, -1, 1}), Error);
}

TEST(ForwardKinematics, HandComputedChain) {
  // Root at (1, 2, 3) turned 90 deg about Z; joint 1 turns another 90 deg.
  torch::Tensor local = torch::stack({rot_z(kPi / 2), rot_z(kPi / 2), torch::eye(3, torch::kFloat64)});
  torch::Tensor offsets = f64({7, 7, 7, 0, 10, 0, 5, 0, 0}, {3, 3});
  FkResult fk = forward_kinematics(local, f64({1, 2, 3}, {3}), offsets, {-1, 0, 1});
  // p1 = p0 + Rz90 (0,10,0) = (-9, 2, 3); p2 = p1 + Rz180 (5,0,0) = (-14, 2, 3).
  EXPECT_TRUE(torch::allclose(fk.positions, f64({1, 2, 3, -9, 2, 3, -14, 2, 3}, {3, 3}), 1e-12, 1e-12))
      << fk.positions;
  EXPECT_TRUE(torch::allclose(fk.rotations[2], rot_z(kPi), 1e-12, 1e-12));
  EXPECT_TRUE(torch::allclose(fk.rotations[0], rot_z(kPi / 2), 1e-12, 1e-12));
}

TEST(ForwardKinematics, RootTranslationShiftsEveryJoint) {
  torch::manual_seed(2);
  torch::Tensor local = axis_angle_to_matrix(torch::randn({4, 6, 3}, torch::kFloat64));
  torch::Tensor root = torch::randn({4, 3}, torch::kFloat64);
  torch::Tensor shift = f64({30, -5, 12}, {3});
  FkResult a = forward_kinematics(local, root, tree_offsets(), kTree);
  FkResult b = forward_kinematics(local, root + shift, tree_offsets(), kTree);
  EXPECT_TRUE(torch::allclose(b.positions - a.positions, shift.expand({4, 6, 3}), 1e-12, 1e-12));
  EXPECT_TRUE(torch::allclose(a.rotations, b.rotations));
}

TEST(ForwardKinematics, RootQuarterTurnAboutYRotatesOffsets) {
  torch::Tensor identity = torch::eye(3, torch::kFloat64).expand({6, 3, 3}).clone();
  FkResult rest = forward_kinematics(identity, torch::zeros({3}, torch::kFloat64), tree_offsets(), kTree);
  // At rest every joint sits at the sum of offsets down its chain: joint 4 = (5,0,0) + (0,-20,1).
  EXPECT_TRUE(torch::allclose(rest.positions[4], f64({5, -20, 1}, {3})));
  torch::Tensor turned = identity.clone();
  turned[0] = rotation_about_y(torch::tensor(kPi / 2, torch::kFloat64));
  FkResult fk = forward_kinematics(turned, torch::zeros({3}, torch::kFloat64), tree_offsets(), kTree);
  // Ry(90): (x, y, z) -> (z, y, -x).
  torch::Tensor r = rest.positions;
  torch::Tensor expected = torch::stack({r.select(-1, 2), r.select(-1, 1), -r.select(-1, 0)}, -1);
  EXPECT_TRUE(torch::allclose(fk.positions, expected, 1e-12, 1e-12)) << fk.positions;
}

TEST(ForwardKinematics, MatchesPerJointRecursionWithBroadcasting) {
  torch::manual_seed(4);
  torch::Tensor local = axis_angle_to_matrix(torch::randn({2, 5, 6, 3}, torch::kFloat64));
  // Per-window offsets [2, 1, 6, 3] and one root per window [2, 1, 3].
  torch::Tensor offsets = tree_offsets() * (1 + torch::rand({2, 1, 1, 1}, torch::kFloat64));
  torch::Tensor root = torch::randn({2, 1, 3}, torch::kFloat64);
  FkResult fk = forward_kinematics(local, root, offsets, kTree);
  FkResult ref = naive_fk(local, root.expand({2, 5, 3}), offsets.expand({2, 5, 6, 3}), kTree);
  EXPECT_EQ(fk.positions.sizes(), (std::vector<int64_t>{2, 5, 6, 3}));
  EXPECT_TRUE(torch::allclose(fk.positions, ref.positions, 1e-12, 1e-12));
  EXPECT_TRUE(torch::allclose(fk.rotations, ref.rotations, 1e-12, 1e-12));
  // Float32 in, float32 out (offsets given in float64 are converted).
  FkResult f = forward_kinematics(local.to(torch::kFloat32), root.to(torch::kFloat32), offsets, kTree);
  EXPECT_EQ(f.positions.scalar_type(), torch::kFloat32);
}

TEST(ForwardKinematics, GradientWrtSixDAndRoot) {
  torch::manual_seed(6);
  torch::Tensor sixd = matrix_to_6d(axis_angle_to_matrix(torch::randn({2, 6, 3}, torch::kFloat64)));
  torch::Tensor root = torch::randn({2, 3}, torch::kFloat64);
  funphase::testing::expect_gradient_matches(
      [&](const torch::Tensor& x) { return forward_kinematics(sixd_to_matrix(x), root, tree_offsets(), kTree).positions; },
      sixd);
  funphase::testing::expect_gradient_matches(
      [&](const torch::Tensor& x) {
        auto fk = forward_kinematics(sixd_to_matrix(sixd), x, tree_offsets(), kTree);
        return fk.positions;
      },
      root);
  torch::Tensor axis_angle = torch::randn({2, 6, 3}, torch::kFloat64);
  funphase::testing::expect_gradient_matches(
      [&](const torch::Tensor& x) { return forward_kinematics(axis_angle_to_matrix(x), root, tree_offsets(), kTree).rotations; },
      axis_angle);
}

TEST(ForwardKinematics, RealSkeletonMatchesRecursion) {
  auto file = funphase::testing::first_bvh(funphase::testing::shared_data() / "bandai_namco");
  if (file.empty()) GTEST_SKIP() << "no shared data";
  Skeleton skeleton = funphase::testing::scan_bvh_hierarchy(file);
  torch::manual_seed(8);
  torch::Tensor local = axis_angle_to_matrix(0.5 * torch::randn({3, skeleton.num_joints(), 3}, torch::kFloat64));
  torch::Tensor root = torch::randn({3, 3}, torch::kFloat64) * 100;
  FkResult fk = forward_kinematics(local, root, skeleton);
  FkResult ref = naive_fk(local, root, skeleton.offset_tensor(torch::kFloat64), skeleton.parents);
  EXPECT_TRUE(torch::allclose(fk.positions, ref.positions, 1e-10, 1e-10));
  // Rigid motion keeps every bone's length.
  for (int64_t j = 1; j < skeleton.num_joints(); ++j) {
    torch::Tensor bone = fk.positions.select(-2, j) - fk.positions.select(-2, skeleton.parents[static_cast<size_t>(j)]);
    double rest = skeleton.offset_tensor(torch::kFloat64)[j].norm().item<double>();
    EXPECT_TRUE(torch::allclose(bone.norm(2, -1), torch::full({3}, rest, torch::kFloat64), 1e-9, 1e-9));
  }
}
