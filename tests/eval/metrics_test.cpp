// Metrics on hand-made motions whose answers are worked out by hand: a static
// pose, a constant-velocity slide, a pure sinusoid, a foot pushed below the
// ground.
#include <cmath>

#include <gtest/gtest.h>
#include <torch/torch.h>

#include "funphase/core/error.h"
#include "funphase/data/loaders.h"
#include "funphase/eval/metrics.h"
#include "funphase/motion/rotation.h"
#include "support/test_support.h"

namespace funphase::eval {
namespace {

// Root at hip height with two toes straight below it, 10 cm either side;
// identity rotations put the toes at the root + offset.
motion::Skeleton two_toes(double left_drop = 90.0) {
  motion::Skeleton s;
  s.names = {"Hips", "LeftToe", "RightToe"};
  s.parents = {-1, 0, 0};
  s.offsets = {{0, 0, 0}, {10, -left_drop, 0}, {-10, -90, 0}};
  s.euler_orders = {"ZXY", "ZXY", "ZXY"};
  s.end_sites = {{}, {}, {}};
  return s;
}

// T frames at `fps`; root at (vx·t, 90 + y(t), 0) cm.
data::Clip make_clip(int64_t T, double fps, double vx_per_frame, const std::function<double(int64_t)>& y = {},
                     motion::Skeleton skeleton = two_toes()) {
  data::Clip c;
  c.name = "hand_made";
  c.skeleton = std::move(skeleton);
  c.fps = fps;
  c.rotations = torch::zeros({T, 3, 4});
  c.rotations.select(2, 0).fill_(1.0f);
  c.root_positions = torch::zeros({T, 3});
  for (int64_t t = 0; t < T; ++t) {
    c.root_positions[t][0] = static_cast<float>(vx_per_frame * t);
    c.root_positions[t][1] = static_cast<float>(90.0 + (y ? y(t) : 0.0));
  }
  return c;
}

double metric(const std::string& name, const Motion& m, const Motion* ref = nullptr) {
  auto metric = make_metric(name);
  auto acc = metric->start();
  acc->add(m, ref);
  return acc->value();
}

const std::vector<int64_t> kToes{1, 2};

TEST(Metrics, InterfaceListsTheTableColumnsWithUnitsAndDirections) {
  auto all = reconstruction_metrics();
  std::vector<std::string> names;
  for (const auto& m : all) names.push_back(m->info().name);
  EXPECT_EQ(names, (std::vector<std::string>{"position_cm", "rotation_rad", "npss", "foot_sliding", "foot_skate",
                                             "penetration_cm", "acl", "coherence"}));
  EXPECT_EQ(make_metric("position_cm")->info().units, "cm");
  EXPECT_EQ(make_metric("acl")->info().units, "m/s^2");
  EXPECT_TRUE(make_metric("npss")->info().needs_reference);
  EXPECT_FALSE(make_metric("foot_sliding")->info().needs_reference);
  EXPECT_EQ(make_metric("coherence")->info().direction, Direction::HigherIsBetter);
  EXPECT_EQ(make_metric("penetration_cm")->info().direction, Direction::LowerIsBetter);
  EXPECT_THROW(make_metric("fid"), Error);
}

TEST(Metrics, StaticPoseScoresZeroEverywhere) {
  auto m = make_motion(make_clip(60, 30, 0.0), kToes);
  EXPECT_NEAR(m.ground_cm, 0.0, 1e-9);  // toes 90 cm below a root at 90 cm
  EXPECT_NEAR(metric("position_cm", m, &m), 0.0, 1e-12);
  EXPECT_NEAR(metric("rotation_rad", m, &m), 0.0, 1e-6);
  EXPECT_NEAR(metric("npss", m, &m), 0.0, 1e-12);
  EXPECT_NEAR(metric("foot_sliding", m), 0.0, 1e-12);  // nothing slid: 0 even with a still root
  EXPECT_NEAR(metric("foot_skate", m), 0.0, 1e-12);
  EXPECT_NEAR(metric("penetration_cm", m), 0.0, 1e-12);
  EXPECT_NEAR(metric("acl", m), 0.0, 1e-12);
  EXPECT_TRUE(std::isnan(metric("coherence", m)));  // no root motion to divide by
}

TEST(Metrics, ConstantVelocitySlide) {
  // 2 cm per frame at 30 fps = 60 cm/s, feet planted on the ground and dragged along.
  auto slide = make_motion(make_clip(31, 30, 2.0), kToes);
  EXPECT_NEAR(metric("foot_sliding", slide), 1.0, 1e-9);  // toe step / root step
  EXPECT_NEAR(metric("foot_skate", slide), 1.0, 1e-12);   // 60 cm/s > 50 cm/s on every step
  EXPECT_NEAR(metric("acl", slide), 0.0, 1e-9);
  EXPECT_NEAR(metric("coherence", slide), 1.0, 1e-9);     // every joint moves as the root does
  // 1 cm per frame = 30 cm/s: still sliding by CAMDM, not skating by GMD's speed threshold.
  auto slow = make_motion(make_clip(31, 30, 1.0), kToes);
  EXPECT_NEAR(metric("foot_sliding", slow), 1.0, 1e-9);
  EXPECT_NEAR(metric("foot_skate", slow), 0.0, 1e-12);
  // Against the static pose: every joint is 2t cm off at frame t -> mean 2·mean(t) = T-1 = 30 cm.
  auto still = make_motion(make_clip(31, 30, 0.0), kToes);
  EXPECT_NEAR(metric("position_cm", slide, &still), 30.0, 1e-6);
  EXPECT_NEAR(metric("rotation_rad", slide, &still), 0.0, 1e-6);
}

TEST(Metrics, LiftedFeetAreNotInContact) {
  // Toes 6 cm above the lowest toe: above both contact heights, so neither
  // the 1 cm CAMDM nor the 5 cm GMD contact fires.
  auto skeleton = two_toes(84.0);  // left toe 6 cm above the right one
  auto clip = make_clip(31, 30, 3.0, {}, skeleton);
  auto m = make_motion(clip, {1});  // left toe only
  m.ground_cm = -6.0;
  // With only the lifted toe, its own lowest height is the ground: it is in contact.
  EXPECT_NEAR(metric("foot_sliding", m), 1.0, 1e-9);
  auto both = make_motion(clip, kToes);
  // Both toes: contact only for the right one; its step equals the root's.
  EXPECT_NEAR(metric("foot_sliding", both), 1.0, 1e-9);
  EXPECT_NEAR(metric("foot_skate", both), 0.5, 1e-12);  // 90 cm/s, right toe only: half the foot-steps
}

TEST(Metrics, PureSinusoidAccelerationHasTheClosedForm) {
  // y = A sin(2π·7.5 t) sampled at 30 fps: sin(tπ/2) = 0, 1, 0, -1, ...
  // Second difference = -2A sin(tπ/2): 2A cm/frame² on odd frames, 0 on even.
  // Interior frames t = 1..4 of T = 6: mean = A cm/frame² = A·900/100 m/s².
  const double A = 1.5;
  auto clip = make_clip(6, 30, 0.0, [&](int64_t t) { return A * std::sin(t * M_PI / 2); });
  auto m = make_motion(clip, kToes);
  EXPECT_NEAR(metric("acl", m), A * 9.0, 1e-4);
  auto [sum, count] = acceleration_sums(m.positions, 30);
  EXPECT_EQ(count, 4 * 3);
  EXPECT_NEAR(sum / count, A * 9.0, 1e-4);
}

torch::Tensor wave(int64_t T, double k, double phase = 0.0, double amplitude = 1.0) {
  auto n = torch::arange(T, torch::kFloat64);
  return amplitude * torch::cos(2 * M_PI * k * n / T + phase);
}

TEST(Metrics, NpssOfShiftedFrequencyIsOne) {
  // cos at bin 2 against bin 3 of 16: power 1/2 at k and 16-k each; the
  // cumulative sums differ by 1/2 on bins 2 and 13 only -> EMD 1.
  const int64_t T = 16;
  auto ref = wave(T, 2).unsqueeze(1), pred = wave(T, 3).unsqueeze(1);
  auto [weighted, weight] = npss_sums(pred, ref);
  EXPECT_NEAR(weight, T * T / 2.0, 1e-9);  // |FFT|² = (T/2)² at two bins
  EXPECT_NEAR(weighted / weight, 1.0, 1e-12);
  auto [same, w2] = npss_sums(ref, ref);
  EXPECT_NEAR(same / w2, 0.0, 1e-12);
}

TEST(Metrics, NpssIsWeightedByTheReferencesPower) {
  // Feature 0: EMD 1, power W; feature 1 (amplitude 2): EMD 0, power 4W -> 1/5.
  const int64_t T = 16;
  auto ref = torch::stack({wave(T, 2), wave(T, 2, 0, 2)}, 1);
  auto pred = torch::stack({wave(T, 3), wave(T, 2, 0.7, 2)}, 1);  // a phase shift keeps |FFT|²
  auto [weighted, weight] = npss_sums(pred, ref);
  EXPECT_NEAR(weighted / weight, 0.2, 1e-12);
}

TEST(Metrics, NpssDiffersFromTheRealPartVariant) {
  // Same power spectrum (a phase change), different real parts: the metric is 0,
  // LaFAN1's Re(FFT)² variant is not. Re(FFT) of the sine at bin 3 is zero, so
  // the variant sees only bins 2 and 14 in the prediction: EMD 0.25 + 0.25.
  const int64_t T = 16;
  auto ref = (wave(T, 2) + wave(T, 3)).unsqueeze(1);
  auto pred = (wave(T, 2) + wave(T, 3, -M_PI / 2)).unsqueeze(1);
  auto [a, b] = npss_sums(pred, ref);
  auto [c, d] = npss_sums_real_part(pred, ref);
  EXPECT_NEAR(a / b, 0.0, 1e-12);
  EXPECT_NEAR(c / d, 0.5, 1e-9);
}

TEST(Metrics, NpssOfMotionsUsesJointRotations) {
  // A joint rotating back and forth vs the same joint still: not zero; the
  // root's translation alone (a slide) is not a feature.
  auto a = make_clip(60, 30, 0.0), b = make_clip(60, 30, 2.0);
  auto ma = make_motion(a, kToes), mb = make_motion(b, kToes);
  EXPECT_NEAR(metric("npss", mb, &ma), 0.0, 1e-12);
  auto swing = a;
  for (int64_t t = 0; t < 60; ++t) {
    const double angle = 0.8 * std::sin(2 * M_PI * t / 15.0);
    swing.rotations[t][1][0] = static_cast<float>(std::cos(angle / 2));
    swing.rotations[t][1][1] = static_cast<float>(std::sin(angle / 2));
  }
  auto ms = make_motion(swing, kToes);
  EXPECT_GT(metric("npss", ms, &ma), 0.01);
}

TEST(Metrics, RotationErrorIsTheMeanGeodesicAngle) {
  // One of three joints turned by 0.6 rad on every frame -> 0.2 rad on average.
  auto a = make_clip(10, 30, 0.0), b = a;
  b.rotations = a.rotations.clone();
  for (int64_t t = 0; t < 10; ++t) {
    b.rotations[t][2][0] = static_cast<float>(std::cos(0.3));
    b.rotations[t][2][2] = static_cast<float>(std::sin(0.3));
  }
  auto ma = make_motion(a, kToes), mb = make_motion(b, kToes);
  EXPECT_NEAR(metric("rotation_rad", mb, &ma), 0.2, 1e-6);
}

TEST(Metrics, FootPushedBelowTheGround) {
  // The left toe 3 cm below the ground plane (y = 0), the right one on it:
  // mean depth over both feet and all frames = 1.5 cm.
  auto clip = make_clip(20, 30, 0.0, {}, two_toes(93.0));
  auto m = make_motion(clip, kToes, /*ground_cm=*/0.0);
  EXPECT_NEAR(metric("penetration_cm", m), 1.5, 1e-5);
  // Measured against its own lowest foot, nothing is below the ground.
  EXPECT_NEAR(metric("penetration_cm", make_motion(clip, kToes)), 0.0, 1e-9);
}

TEST(Metrics, SumsPoolOverMotionsFrameWeighted) {
  // Position error of a 31-frame slide (30 cm) and a 11-frame one (10 cm),
  // pooled by joint-frames: (30·31 + 10·11) / 42.
  auto s1 = make_motion(make_clip(31, 30, 2.0), kToes), r1 = make_motion(make_clip(31, 30, 0.0), kToes);
  auto s2 = make_motion(make_clip(11, 30, 2.0), kToes), r2 = make_motion(make_clip(11, 30, 0.0), kToes);
  double v = evaluate(*make_metric("position_cm"), {s1, s2}, {r1, r2});
  EXPECT_NEAR(v, (30.0 * 31 + 10.0 * 11) / 42.0, 1e-6);
  EXPECT_THROW(evaluate(*make_metric("position_cm"), {s1}, {r2}), Error);  // frame counts differ
  EXPECT_TRUE(std::isnan(make_metric("acl")->start()->value()));
}

TEST(Metrics, DogFrontPawsCountAsFeet) {
  auto file = funphase::testing::shared_data() / "mann_dog" / "bvh" / "D1_001_KAN01_001.bvh";
  if (!std::filesystem::exists(file)) GTEST_SKIP() << "no " << file;
  auto clip = data::load_clips(file).front();
  auto feet = select_feet(clip.skeleton, auto_foot_patterns(clip));
  std::vector<std::string> names;
  for (auto f : feet) names.push_back(clip.skeleton.names[static_cast<size_t>(f)]);
  EXPECT_EQ(names.size(), 4u);
  for (const char* paw : {"LeftHand", "RightHand", "LeftFoot", "RightFoot"}) {
    EXPECT_NE(std::find(names.begin(), names.end(), paw), names.end()) << paw;
  }
  // Explicit patterns override.
  auto hind = select_feet(clip.skeleton, {"foot"});
  EXPECT_EQ(hind.size(), 2u);
  EXPECT_THROW(select_feet(clip.skeleton, {"wing"}), Error);
}

TEST(Metrics, HumanDatasetsKeepTwoFeet) {
  // Bandai Namco and 100STYLE skeletons have hands too; they hang, so the
  // automatic patterns leave them out.
  for (const auto& dir : {funphase::testing::shared_data() / "bandai_namco" / "dataset-2" / "data",
                          funphase::testing::shared_data() / "100style_sample" / "bvh"}) {
    if (!std::filesystem::exists(dir)) GTEST_SKIP() << "no " << dir;
    auto file = data::list_bvh_files(dir).front();
    auto clip = data::load_clips(file).front();
    auto feet = select_feet(clip.skeleton, auto_foot_patterns(clip));
    EXPECT_EQ(feet.size(), 2u) << file;
    for (auto f : feet) {
      EXPECT_EQ(clip.skeleton.names[static_cast<size_t>(f)].find("Hand"), std::string::npos) << file;
    }
  }
}

TEST(Metrics, HumanHandsAreNotFeet) {
  // Hands hanging 80 cm above the ground stay out of the foot set.
  motion::Skeleton s;
  s.names = {"Hips", "LeftFoot", "RightFoot", "LeftHand", "RightHand"};
  s.parents = {-1, 0, 0, 0, 0};
  s.offsets = {{0, 0, 0}, {10, -90, 0}, {-10, -90, 0}, {20, -10, 0}, {-20, -10, 0}};
  s.euler_orders = std::vector<std::string>(5, "ZXY");
  s.end_sites = std::vector<std::vector<motion::Vec3>>(5);
  data::Clip c;
  c.skeleton = s;
  c.fps = 30;
  c.rotations = torch::zeros({4, 5, 4});
  c.rotations.select(2, 0).fill_(1.0f);
  c.root_positions = torch::tensor({0.0f, 90.0f, 0.0f}).repeat({4, 1});
  auto patterns = auto_foot_patterns(c);
  EXPECT_EQ(std::find(patterns.begin(), patterns.end(), "hand"), patterns.end());
  // The same skeleton on all fours: hands at the feet's height.
  c.skeleton.offsets[3] = {20, -88, 0};
  c.skeleton.offsets[4] = {-20, -88, 0};
  patterns = auto_foot_patterns(c);
  EXPECT_NE(std::find(patterns.begin(), patterns.end(), "hand"), patterns.end());
}

}  // namespace
}  // namespace funphase::eval
