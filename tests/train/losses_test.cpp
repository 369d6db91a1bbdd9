#include "funphase/train/losses.h"

#include <gtest/gtest.h>
#include <torch/torch.h>

#include <cmath>

#include "funphase/motion/rotation.h"
#include "support/test_support.h"

using namespace funphase;
using namespace funphase::train;

namespace {

// Two windows of a 3-joint chain (root -> knee -> foot), Q frames at 60 fps,
// standing still with the foot on the ground.
LossInputs still_chain(int64_t Q = 6) {
  const int64_t B = 2, J = 3;
  LossInputs in;
  auto eye6 = motion::matrix_to_6d(torch::eye(3)).view({1, 1, 1, 6});
  in.target_rot6d = eye6.expand({B, Q, J, 6}).clone();
  in.pred_rot6d = in.target_rot6d.clone();
  in.target_root = torch::zeros({B, Q, 3});
  in.pred_root = torch::zeros({B, Q, 3});
  in.root_mean = torch::tensor({0.0f, 100.0f, 0.0f});
  in.root_std = torch::ones({3});
  in.offsets = torch::tensor({0.0f, 0.0f, 0.0f, 0.0f, -50.0f, 0.0f, 0.0f, -50.0f, 0.0f}).view({1, J, 3}).expand({B, J, 3}).clone();
  // Root at height 100, foot at 0.
  in.target_positions = torch::tensor({0.0f, 100.0f, 0.0f, 0.0f, 50.0f, 0.0f, 0.0f, 0.0f, 0.0f}).view({1, 1, J, 3}).expand({B, Q, J, 3}).clone();
  in.query_joints = torch::arange(J, torch::kInt64);
  in.query_times = (torch::arange(Q, torch::kFloat32) / 60.0).unsqueeze(0).expand({B, Q}).clone();
  in.joint_mask = torch::ones({B, J}, torch::kBool);
  in.skeleton_index = torch::zeros({B}, torch::kInt64);
  in.parents = {{-1, 0, 1}};
  in.feet = {{2}};
  return in;
}

}  // namespace

TEST(FunPhaseLoss, PerfectPredictionIsZero) {
  auto terms = funphase_loss(still_chain());
  EXPECT_NEAR(terms.total.item<double>(), 0.0, 1e-6);
  EXPECT_NEAR(terms.fk.item<double>(), 0.0, 1e-8);
}

TEST(FunPhaseLoss, RotationTermIsTheGeodesicAngle) {
  auto in = still_chain();
  // Knee bent by 0.3 rad in the prediction: rotation loss = 0.3 averaged over 3 joints.
  auto bent = motion::matrix_to_6d(motion::euler_to_matrix(torch::tensor({0.0f, 0.3f, 0.0f}), "ZXY"));
  in.pred_rot6d.select(2, 1).copy_(bent.view({1, 1, 6}).expand({2, 6, 6}));
  auto terms = funphase_loss(in);
  EXPECT_NEAR(terms.rotation.item<double>(), 0.3 / 3.0, 1e-5);
  // The foot moved: a knee rotation of 0.3 rad about X swings the 50 cm shin.
  double dy = 50.0 * (1.0 - std::cos(0.3)), dz = 50.0 * std::sin(0.3);
  double expected_fk = (dy * dy + dz * dz) * 1e-4 / 9.0;  // one joint of three, squared metres, mean over xyz
  EXPECT_NEAR(terms.fk.item<double>(), expected_fk, 1e-5);
}

TEST(FunPhaseLoss, RootAndFkTermsOfAShiftedRoot) {
  auto in = still_chain();
  in.pred_root.select(2, 0).fill_(2.0f);  // 2 cm (std 1) to the side
  auto terms = funphase_loss(in);
  EXPECT_NEAR(terms.root.item<double>(), 4.0 / 3.0, 1e-5);
  EXPECT_NEAR(terms.fk.item<double>(), (0.02 * 0.02) / 3.0, 1e-7);
}

TEST(FunPhaseLoss, FootSlidingWhileTargetIsPlanted) {
  auto in = still_chain();
  // Predicted root glides at 30 cm/s along +x: the foot slides at 0.3 m/s.
  auto t = in.query_times.unsqueeze(-1);
  in.pred_root.select(2, 0).copy_((t * 30.0f).squeeze(-1));
  auto terms = funphase_loss(in);
  EXPECT_NEAR(terms.foot.item<double>(), 0.3 * 0.3, 1e-4);
}

TEST(FunPhaseLoss, PenetrationBelowTheGround) {
  auto in = still_chain();
  in.pred_root.select(2, 1).fill_(-3.0f);  // whole body 3 cm lower: foot 3 cm below ground
  auto terms = funphase_loss(in);
  EXPECT_NEAR(terms.foot.item<double>(), 0.03 * 0.03, 1e-6);
}

TEST(FunPhaseLoss, UndecodedJointsKeepTheTruthInFk) {
  auto in = still_chain();
  auto bent = motion::matrix_to_6d(motion::euler_to_matrix(torch::tensor({0.0f, 0.3f, 0.0f}), "ZXY"));
  // Only the root and the foot are decoded; the knee is not.
  in.query_joints = torch::tensor({0, 2}, torch::kInt64);
  in.pred_rot6d = in.target_rot6d.index_select(2, in.query_joints).clone();
  auto terms = funphase_loss(in);
  EXPECT_NEAR(terms.total.item<double>(), 0.0, 1e-6);
  in.pred_rot6d.select(2, 1).copy_(bent.view({1, 1, 6}).expand({2, 6, 6}));  // the foot rotates: no position change
  terms = funphase_loss(in);
  EXPECT_NEAR(terms.rotation.item<double>(), 0.3 / 2.0, 1e-5);
  EXPECT_NEAR(terms.fk.item<double>(), 0.0, 1e-8);
}

TEST(FunPhaseLoss, GradientsReachThePrediction) {
  auto in = still_chain();
  in.pred_rot6d = (in.pred_rot6d + 0.05 * torch::randn_like(in.pred_rot6d)).requires_grad_(true);
  in.pred_root = (0.1 * torch::randn_like(in.pred_root)).requires_grad_(true);
  auto terms = funphase_loss(in);
  terms.total.backward();
  EXPECT_TRUE(torch::isfinite(in.pred_rot6d.grad()).all().item<bool>());
  EXPECT_GT(in.pred_rot6d.grad().abs().sum().item<double>(), 0.0);
  EXPECT_GT(in.pred_root.grad().abs().sum().item<double>(), 0.0);
}

TEST(FunPhaseLoss, VelocityTermOfAGlidingRoot) {
  auto in = still_chain();
  // A constant offset moves no joint relative to the truth from one query
  // to the next: no velocity error, though the FK error is large.
  in.pred_root.select(2, 0).fill_(5.0f);
  auto terms = funphase_loss(in);
  EXPECT_NEAR(terms.velocity.item<double>(), 0.0, 1e-8);
  EXPECT_GT(terms.fk.item<double>(), 1e-4);
  // Gliding at 30 cm/s along +x: every joint's velocity is off by 0.3 m/s in x,
  // the mean over xyz of the squared error is 0.09 / 3.
  in.pred_root.select(2, 0).copy_(in.query_times * 30.0f);
  terms = funphase_loss(in);
  EXPECT_NEAR(terms.velocity.item<double>(), 0.09 / 3.0, 1e-5);
  // Off by default; counted with a weight.
  const LossWeights d;
  EXPECT_NEAR(terms.total.item<double>(),
              (d.rotation * terms.rotation + d.root * terms.root + d.fk * terms.fk + d.foot * terms.foot).item<double>(),
              1e-5);
  LossWeights w;
  w.velocity = 2.0;
  auto weighted = funphase_loss(in, w);
  EXPECT_NEAR(weighted.total.item<double>() - terms.total.item<double>(), 2.0 * 0.09 / 3.0, 1e-5);
}

TEST(FunPhaseLoss, VelocityTermSkipsQueriesTooCloseInTime) {
  auto in = still_chain(3);
  // Queries at 0, 1e-6 s and 1/60 s; the prediction jumps 1 cm between the
  // first two. The close pair is left out; the other pair sees the 1 cm step
  // back over 1/60 s less the 1e-6 s.
  in.query_times = torch::tensor({0.0f, 1e-6f, 1.0f / 60.0f}).unsqueeze(0).expand({2, 3}).clone();
  in.pred_root.select(2, 0).copy_(torch::tensor({0.0f, 1.0f, 0.0f}).unsqueeze(0).expand({2, 3}));
  auto terms = funphase_loss(in);
  ASSERT_TRUE(std::isfinite(terms.velocity.item<double>()));
  const double rate = 0.01 / (1.0 / 60.0 - 1e-6);  // m/s on the kept pair, x only
  EXPECT_NEAR(terms.velocity.item<double>(), rate * rate / 3.0, 1e-3);  // mean over xyz
}

namespace {

// Phase parameters [1, C] from per-channel shifts, amplitudes and
// frequencies (cycles per unit τ; 2π f turns per window).
nn::PhaseParams phases(std::vector<double> shift, std::vector<double> amplitude, std::vector<double> frequency) {
  nn::PhaseParams p;
  p.shift = torch::tensor(shift, torch::kFloat64).unsqueeze(0);
  p.amplitude = torch::tensor(amplitude, torch::kFloat64).unsqueeze(0);
  p.frequency = torch::tensor(frequency, torch::kFloat64).unsqueeze(0);
  p.offset = torch::zeros_like(p.shift);
  return p;
}

}  // namespace

TEST(PhaseConsistency, ZeroWhenTheShiftAdvancesWithTheFrequency) {
  // Two turns per window (f = 2/2π), moved a quarter window: s goes back by
  // half a turn (and once more round the circle is the same phase).
  const double f = 2.0 / (2.0 * M_PI);
  auto a = phases({0.1, 0.3}, {1.0, 2.0}, {f, f});
  auto b = phases({0.1 - 0.5, 0.3 - 0.5 + 1.0}, {1.0, 2.0}, {f, f});
  auto moved = torch::tensor({0.25}, torch::kFloat64);
  EXPECT_NEAR(phase_consistency_loss(a, b, moved).item<double>(), 0.0, 1e-12);
  // Moved the other way (an earlier window) it advances the other way: the
  // same shifts are then a full turn apart, also consistent; a quarter turn
  // off costs 1 - cos(π/2) = 1 on every channel.
  EXPECT_NEAR(phase_consistency_loss(a, b, -moved).item<double>(), 0.0, 1e-12);
  auto off = phases({0.1 - 0.25, 0.3 - 0.25}, {1.0, 2.0}, {f, f});
  EXPECT_NEAR(phase_consistency_loss(a, off, moved).item<double>(), 1.0, 1e-12);
}

TEST(PhaseConsistency, ChannelsCountByTheirShareOfAmplitude) {
  // Channel 0 consistent (unmoved, same shift), channel 1 half a turn off
  // (cost 2); amplitude products 3 and 1: the loss is 2 · 1/4.
  auto a = phases({0.0, 0.0}, {3.0, 1.0}, {0.5, 0.5});
  auto b = phases({0.0, 0.5}, {1.0, 1.0}, {0.5, 0.5});
  EXPECT_NEAR(phase_consistency_loss(a, b, torch::zeros({1}, torch::kFloat64)).item<double>(), 0.5, 1e-12);
  // Shrinking the off channel's amplitude does not lower the loss through
  // the weights: they carry no gradient.
  // (A quarter turn off, where the cost has its steepest slope.)
  auto quarter = phases({0.0, 0.25}, {1.0, 1.0}, {0.5, 0.5});
  a.amplitude.requires_grad_(true);
  a.shift.requires_grad_(true);
  phase_consistency_loss(a, quarter, torch::zeros({1}, torch::kFloat64)).backward();
  EXPECT_FALSE(a.amplitude.grad().defined() && a.amplitude.grad().abs().sum().item<double>() > 0);
  ASSERT_TRUE(a.shift.grad().defined());
  // d/ds_a of 1/4 · (1 - cos 2π(0.25 - s_a)) at s_a = 0: -1/4 · 2π.
  EXPECT_NEAR(a.shift.grad()[0][1].item<double>(), -0.25 * 2 * M_PI, 1e-9);
}

TEST(PhaseConsistency, GradientsMatchFiniteDifferences) {
  auto a = phases({0.1, -0.2, 0.4}, {1.0, 0.5, 2.0}, {0.3, 0.6, 1.1});
  auto b = phases({-0.3, 0.2, 0.1}, {0.7, 1.5, 1.0}, {0.35, 0.5, 1.0});
  auto moved = torch::tensor({0.2}, torch::kFloat64);
  funphase::testing::expect_gradient_matches(
      [&](const torch::Tensor& s) {
        nn::PhaseParams x = b;
        x.shift = s;
        return phase_consistency_loss(a, x, moved);
      },
      b.shift);
  funphase::testing::expect_gradient_matches(
      [&](const torch::Tensor& f) {
        nn::PhaseParams x = a;
        x.frequency = f;
        return phase_consistency_loss(x, b, moved);
      },
      a.frequency);
}
