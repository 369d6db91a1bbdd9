#include "funphase/motion/contacts.h"

#include <gtest/gtest.h>
#include <torch/torch.h>

#include "funphase/core/error.h"

using namespace funphase;
using namespace funphase::motion;

namespace {

// 30 frames at 30 fps of 3 joints; joint 1 and 2 are feet. Foot 1: frames
// 0-9 standing on the ground (y = 2), 10-19 lifted to y = 20, 20-29 on the
// ground but sliding at 300 cm/s. Foot 2 stays planted at y = 0 for all frames.
torch::Tensor trajectory() {
  torch::Tensor p = torch::zeros({30, 3, 3}, torch::kFloat64);
  p.select(1, 0).select(1, 1).fill_(90);  // the hips
  for (int64_t t = 0; t < 30; ++t) {
    if (t < 10) {
      p[t][1] = torch::tensor({10.0, 2.0, 0.0}, torch::kFloat64);
    } else if (t < 20) {
      p[t][1] = torch::tensor({10.0, 20.0, 0.0}, torch::kFloat64);
    } else {
      p[t][1] = torch::tensor({10.0 + 10.0 * static_cast<double>(t - 20), 1.0, 0.0}, torch::kFloat64);
    }
    p[t][2] = torch::tensor({-10.0, 0.0, 5.0}, torch::kFloat64);
  }
  return p;
}

}  // namespace

TEST(Contacts, RejectsBadInput) {
  torch::Tensor p = trajectory();
  EXPECT_THROW(ground_height(p, {}), Error);
  EXPECT_THROW(ground_height(p, {3}), Error);
  EXPECT_THROW(ground_height(torch::zeros({30, 3}), {1}), Error);
  EXPECT_THROW(foot_contacts(p, {1}, 0.0, 0.0), Error);
  EXPECT_THROW(foot_contacts(p, {-1}, 30.0, 0.0), Error);
}

TEST(Contacts, GroundHeightIsTheFifthPercentile) {
  torch::Tensor p = torch::zeros({100, 2, 3});
  // Foot heights 0..99 with two outliers far below: the 5th percentile
  // of 0..99 ignores them (linear interpolation: 4.95 of 0..99 -> ~2.9 with
  // the two outliers at the bottom).
  for (int64_t t = 0; t < 100; ++t) p[t][1][1] = static_cast<float>(t);
  p[0][1][1] = -500;
  p[1][1][1] = -400;
  double g = ground_height(p, {1});
  torch::Tensor sorted = std::get<0>(p.select(-2, 1).select(-1, 1).to(torch::kFloat64).sort());
  double expected = sorted[4].item<double>() + 0.95 * (sorted[5].item<double>() - sorted[4].item<double>());
  EXPECT_NEAR(g, expected, 1e-9);
  EXPECT_GT(g, 0.0);
  EXPECT_NEAR(ground_height(trajectory(), {2}), 0.0, 1e-12);
}

TEST(Contacts, StandingLiftedAndSliding) {
  torch::Tensor p = trajectory();
  torch::Tensor c = foot_contacts(p, {1, 2}, 30.0, 0.0);
  ASSERT_EQ(c.sizes(), (std::vector<int64_t>{30, 2}));
  EXPECT_EQ(c.scalar_type(), torch::kBool);
  auto foot = c.select(1, 0);
  for (int64_t t = 0; t < 9; ++t) EXPECT_TRUE(foot[t].item<bool>()) << "standing frame " << t;
  for (int64_t t = 9; t < 21; ++t) EXPECT_FALSE(foot[t].item<bool>()) << "lifting/lifted frame " << t;
  for (int64_t t = 21; t < 30; ++t) EXPECT_FALSE(foot[t].item<bool>()) << "sliding frame " << t;
  EXPECT_TRUE(c.select(1, 1).all().item<bool>());
  // A raised ground puts the planted foot 10 cm below it: still contact;
  // a ground far below the feet: none.
  EXPECT_TRUE(foot_contacts(p, {2}, 30.0, 10.0).all().item<bool>());
  EXPECT_FALSE(foot_contacts(p, {2}, 30.0, -10.0).any().item<bool>());
  // Slower sliding passes a looser speed threshold.
  ContactOptions loose;
  loose.speed_threshold_cm_s = 400.0;
  torch::Tensor l = foot_contacts(p, {1}, 30.0, 0.0, loose);
  EXPECT_TRUE(l[25][0].item<bool>());
}

TEST(Contacts, BatchedAndShortClips) {
  torch::Tensor p = trajectory();
  torch::Tensor batch = torch::stack({p, p + torch::tensor({0.0, 50.0, 0.0}, torch::kFloat64)});
  torch::Tensor c = foot_contacts(batch, {1, 2}, 30.0, 0.0);
  ASSERT_EQ(c.sizes(), (std::vector<int64_t>{2, 30, 2}));
  EXPECT_TRUE(torch::equal(c[0], foot_contacts(p, {1, 2}, 30.0, 0.0)));
  EXPECT_FALSE(c[1].any().item<bool>());
  // One and two frames: defined, finite.
  EXPECT_EQ(foot_contacts(p.narrow(0, 0, 1), {2}, 30.0, 0.0).sizes(), (std::vector<int64_t>{1, 1}));
  EXPECT_TRUE(foot_contacts(p.narrow(0, 0, 2), {2}, 30.0, 0.0).all().item<bool>());
}
