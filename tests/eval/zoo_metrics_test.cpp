// Table 3's metrics (eval/zoo_metrics.h) on hand-built motions whose scores
// are known: copies cover everything at no cost, a lifted copy is one unit
// away everywhere, and moving or turning a motion changes nothing.
#include "funphase/eval/zoo_metrics.h"

#include <cmath>
#include <limits>

#include <gtest/gtest.h>
#include <torch/torch.h>

#include "funphase/core/error.h"

namespace funphase::eval {
namespace {

// A 3-joint "pelvis with two hips" walking forward along +Z with a sway:
// joint 1 is the left hip (+X side), joint 2 the right.
torch::Tensor walker(int64_t frames, double phase = 0.0) {
  auto p = torch::zeros({frames, 3, 3}, torch::kFloat64);
  for (int64_t t = 0; t < frames; ++t) {
    const double z = 0.1 * static_cast<double>(t), sway = 0.3 * std::sin(0.5 * static_cast<double>(t) + phase);
    p[t][0] = torch::tensor({sway, 1.0, z}, torch::kFloat64);
    p[t][1] = torch::tensor({sway + 0.5, 1.0, z}, torch::kFloat64);
    p[t][2] = torch::tensor({sway - 0.5, 1.0, z}, torch::kFloat64);
  }
  return p;
}

// positions turned about +Y by `yaw` and moved by (dx, 0, dz).
torch::Tensor moved(const torch::Tensor& p, double yaw, double dx, double dz) {
  const double c = std::cos(yaw), s = std::sin(yaw);
  auto r = torch::tensor({{c, 0.0, s}, {0.0, 1.0, 0.0}, {-s, 0.0, c}}, torch::kFloat64);
  return torch::matmul(p, r.transpose(0, 1)) + torch::tensor({dx, 0.0, dz}, torch::kFloat64);
}

const data::FacingJoints kHips{1, 2};

ZooMotion motion(const torch::Tensor& p) { return zoo_motion(p, kHips); }
std::vector<ZooMotion> motions(const std::vector<torch::Tensor>& ps) {
  std::vector<ZooMotion> out;
  for (const auto& p : ps) out.push_back(motion(p));
  return out;
}

ZooMetricOptions options(int64_t window = 4) {
  ZooMetricOptions o;
  o.window = window;
  return o;
}

TEST(ZooMetrics, MeanBoneLengthByHand) {
  motion::Skeleton s;
  s.names = {"root", "a", "b"};
  s.parents = {-1, 0, 1};
  s.offsets = {{7.0, 7.0, 7.0}, {3.0, 4.0, 0.0}, {0.0, 0.0, 2.0}};  // the root's offset is no bone
  EXPECT_DOUBLE_EQ(mean_bone_length(s), 3.5);
  s.offsets = {{1.0, 0.0, 0.0}, {0.0, 0.0, 0.0}, {0.0, 0.0, 0.0}};
  EXPECT_THROW(mean_bone_length(s), Error);
}

TEST(ZooMetrics, WindowCostIsTheMeanJointDistance) {
  auto a = torch::zeros({1, 2, 1, 3}, torch::kFloat64);
  auto b = torch::zeros({2, 2, 1, 3}, torch::kFloat64);
  b[0][0][0] = torch::tensor({3.0, 4.0, 0.0}, torch::kFloat64);  // 5 away in one frame, 0 in the other
  b[1] += 1.0;                                                   // sqrt(3) away in both frames
  auto c = window_costs(a, b);
  ASSERT_EQ(c.sizes(), (std::vector<int64_t>{1, 2}));
  EXPECT_NEAR(c[0][0].item<double>(), 2.5, 1e-12);
  EXPECT_NEAR(c[0][1].item<double>(), std::sqrt(3.0), 1e-12);
}

TEST(ZooMetrics, NearestCostsInBlocksEqualTheBruteForceMinimum) {
  torch::manual_seed(0);
  // More windows on each side than one block holds, so the blocking runs.
  auto a = torch::randn({300, 2, 1, 3}, torch::kFloat64);
  auto b = torch::randn({5000, 2, 1, 3}, torch::kFloat64);
  auto brute = std::get<0>(window_costs(a, b).min(1));
  EXPECT_TRUE(torch::allclose(nearest_costs(a, b), brute, 0, 1e-12));
  // Intra diversity, in row blocks too (100 windows: 40 rows a block).
  auto w = a.slice(0, 0, 100);
  EXPECT_NEAR(intra_diversity(w), window_costs(w, w).sum().item<double>() / (100.0 * 99.0), 1e-12);
}

TEST(ZooMetrics, CanonicalWindowsIgnoreWhereTheMotionIsAndWhichWayItFaces) {
  auto p = walker(12);
  auto w = canonical_windows(motion(p), options());
  ASSERT_EQ(w.sizes(), (std::vector<int64_t>{9, 4, 3, 3}));
  auto w2 = canonical_windows(motion(moved(p, 0.7, 5.0, -3.0)), options());
  EXPECT_TRUE(torch::allclose(w, w2, 0, 1e-9));
  // Frame 0 of every window: root over the origin, hips along X (facing +Z).
  EXPECT_NEAR(w.select(1, 0).select(1, 0).select(-1, 0).abs().max().item<double>(), 0.0, 1e-12);
  EXPECT_NEAR((w.select(1, 0).select(1, 1) - w.select(1, 0).select(1, 2)).select(-1, 2).abs().max().item<double>(),
              0.0, 1e-12);
  ZooMetricOptions strided = options();
  strided.stride = 4;
  EXPECT_EQ(canonical_windows(motion(p), strided).size(0), 3);  // starts 0, 4, 8
  EXPECT_EQ(canonical_windows(motion(walker(3)), options()).size(0), 0);
}

// Without a left/right pair the facing is the root rotation's +Z, as in training's canonical windows:
// the same clip turned about +Y gives the same windows.
TEST(ZooMetrics, WithoutAJointPairTheRootRotationGivesTheFacing) {
  data::Clip clip;
  clip.skeleton.names = {"body", "head"};
  clip.skeleton.parents = {-1, 0};
  clip.skeleton.offsets = {{0.0, 0.0, 0.0}, {0.0, 0.0, 10.0}};
  clip.skeleton.end_sites.resize(2);
  const int64_t T = 8;
  auto turned = [&](double yaw) {
    data::Clip c = clip;
    c.rotations = torch::zeros({T, 2, 4});
    c.rotations.select(2, 0).fill_(1.0);
    c.rotations[0][0] = torch::tensor({static_cast<float>(std::cos(yaw / 2)), 0.f,
                                       static_cast<float>(std::sin(yaw / 2)), 0.f});
    c.root_positions = torch::zeros({T, 3});
    for (int64_t t = 0; t < T; ++t) {
      const double d = 2.0 * static_cast<double>(t);  // walking forward, along the turned +Z
      c.rotations[t][0] = c.rotations[0][0];
      c.root_positions[t] = torch::tensor({static_cast<float>(d * std::sin(yaw)), 50.f,
                                           static_cast<float>(d * std::cos(yaw))});
    }
    return canonical_windows(zoo_motion(c), options());
  };
  auto straight = turned(0.0), aside = turned(1.1);
  ASSERT_EQ(straight.size(0), 5);
  EXPECT_TRUE(torch::allclose(straight, aside, 0, 1e-5)) << (straight - aside).abs().max();
  EXPECT_NEAR(straight[0][3][1][2].item<double>() - straight[0][3][0][2].item<double>(), 1.0, 1e-5);  // head ahead: +Z
}

TEST(ZooMetrics, CopiesOfTheRealMotionCoverItAtNoCost) {
  std::vector<torch::Tensor> real = {walker(10), walker(10, 1.0)};
  // The generated set is the real one moved and turned: nothing changes.
  std::vector<torch::Tensor> generated = {moved(real[0], 2.0, 1.0, 1.0), moved(real[1], -1.0, 0.0, 4.0)};
  auto s = zoo_scores(motions(generated), motions(real), options());
  EXPECT_DOUBLE_EQ(s.coverage, 1.0);
  EXPECT_NEAR(s.median_match, 0.0, 1e-9);
  EXPECT_NEAR(s.local_diversity, 0.0, 1e-9);
  EXPECT_NEAR(s.intra_diversity_diff, 0.0, 1e-9);
  EXPECT_GT(s.intra_real, 0.0);
  EXPECT_EQ(s.generated_windows, 14);
  EXPECT_EQ(s.real_windows, 14);
  ZooMetricOptions thin = options();
  thin.real_stride = 3;  // real starts 0, 3, 6 of each 10-frame motion
  auto t = zoo_scores(motions(generated), motions(real), thin);
  EXPECT_EQ(t.real_windows, 6);
  EXPECT_EQ(t.generated_windows, 14);
  EXPECT_DOUBLE_EQ(t.coverage, 1.0);
}

TEST(ZooMetrics, ALiftedCopyIsOneUnitAwayEverywhere) {
  std::vector<torch::Tensor> real = {walker(10)};
  auto lifted = real[0] + torch::tensor({0.0, 1.0, 0.0}, torch::kFloat64);  // height is kept by the canonical frame
  auto s = zoo_scores(motions({real[0], lifted}), motions(real), options());
  // Inter: the two generated motions are 1 apart at every joint and frame.
  EXPECT_NEAR(s.inter_diversity, 1.0, 1e-9);
  // Half the generated windows match exactly, half are 1 away.
  EXPECT_NEAR(s.local_diversity, 0.5, 1e-9);
  EXPECT_DOUBLE_EQ(s.coverage, 1.0);
  EXPECT_NEAR(s.intra_diversity_diff, 0.0, 1e-9);  // lifting does not change a motion's own variety

  auto far = zoo_scores(motions({lifted, lifted + torch::tensor({0.0, 1.0, 0.0}, torch::kFloat64)}), motions(real), options());
  EXPECT_DOUBLE_EQ(far.coverage, 0.0);  // the nearest is 1 > 0.349 away
  EXPECT_NEAR(far.median_match, 1.0, 1e-9);
  EXPECT_NEAR(far.local_diversity, 1.5, 1e-9);
}

TEST(ZooMetrics, AStillMotionHasNoIntraDiversity) {
  auto still = walker(1).expand({10, 3, 3}).contiguous();
  auto s = zoo_scores(motions({still, still.clone()}), motions({walker(10)}), options());
  EXPECT_NEAR(s.intra_generated, 0.0, 1e-12);
  EXPECT_NEAR(s.intra_diversity_diff, s.intra_real, 1e-12);
  EXPECT_NEAR(s.inter_diversity, 0.0, 1e-12);
}

TEST(ZooMetrics, SummaryIsMeanAndSampleStdOverCharacters) {
  ZooScores a, b;
  a.coverage = 1.0;
  b.coverage = 0.5;
  a.local_diversity = 0.2;
  b.local_diversity = 0.4;
  auto m = zoo_summary({a, b});
  EXPECT_DOUBLE_EQ(m.coverage.mean, 0.75);
  EXPECT_NEAR(m.coverage.std, std::sqrt(0.125), 1e-12);
  EXPECT_NEAR(m.local_diversity.mean, 0.3, 1e-12);
  EXPECT_EQ(m.characters.size(), 2u);
  // A character without intra diversity is left out of that mean only.
  a.intra_diversity_diff = 0.2;
  b.intra_diversity_diff = std::numeric_limits<double>::quiet_NaN();
  auto n = zoo_summary({a, b});
  EXPECT_DOUBLE_EQ(n.intra_diversity_diff.mean, 0.2);
  EXPECT_EQ(n.intra_diversity_diff.count, 1);
  EXPECT_EQ(n.coverage.count, 2);
}

TEST(ZooMetrics, RefusesWhatItCannotScore) {
  auto p = walker(10);
  EXPECT_THROW(zoo_scores(motions({p}), motions({p}), options()), Error);                    // one generated motion
  EXPECT_THROW(zoo_scores(motions({p, p}), motions({walker(3)}), options()), Error);         // no real window
  EXPECT_THROW(zoo_scores(motions({p, torch::zeros({10, 4, 3}, torch::kFloat64)}), motions({p}), options()), Error);
  ZooMetricOptions bad = options();
  bad.threshold = 0;
  EXPECT_THROW(zoo_scores(motions({p, p}), motions({p}), bad), Error);
}

}  // namespace
}  // namespace funphase::eval
