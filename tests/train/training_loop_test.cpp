// Shared training-loop pieces: per-step generators, index sampling and the
// encoder's input subsampling.
#include "funphase/train/training_loop.h"

#include <gtest/gtest.h>
#include <torch/torch.h>

#include <set>

using namespace funphase::train;

TEST(TrainingLoop, StepGeneratorsRepeatPerSeedAndStep) {
  auto a = step_rng(7, 12), b = step_rng(7, 12), c = step_rng(7, 13), d = step_rng(8, 12);
  const auto first = a();
  EXPECT_EQ(first, b());
  EXPECT_NE(first, c());
  EXPECT_NE(first, d());
}

TEST(TrainingLoop, InputFramesAreSortedDistinctAndWithinTheShareRange) {
  auto rng = step_rng(3, 0);
  std::set<int64_t> sizes;
  for (int i = 0; i < 400; ++i) {
    auto f = sample_input_frames(rng, 60, 0.1);
    const int64_t n = f.size(0);
    EXPECT_GE(n, 6);   // round(0.1 * 60)
    EXPECT_LE(n, 60);
    sizes.insert(n);
    auto v = f.accessor<int64_t, 1>();
    for (int64_t k = 0; k < n; ++k) {
      EXPECT_GE(v[k], 0);
      EXPECT_LT(v[k], 60);
      if (k > 0) {
        EXPECT_LT(v[k - 1], v[k]);
      }
    }
  }
  // u is uniform on [0.1, 1]: over 400 draws both ends of the range occur.
  EXPECT_LE(*sizes.begin(), 10);
  EXPECT_GE(*sizes.rbegin(), 56);
}

TEST(TrainingLoop, InputFramesKeepAtLeastTwoAndAllWhenTheShareIsOne) {
  auto rng = step_rng(0, 0);
  for (int i = 0; i < 50; ++i) EXPECT_GE(sample_input_frames(rng, 30, 0.0).size(0), 2);
  auto all = sample_input_frames(rng, 30, 1.0);
  EXPECT_TRUE(torch::equal(all, torch::arange(30, torch::kInt64)));
  auto before = rng;
  sample_input_frames(rng, 30, 1.0);
  EXPECT_EQ(before(), rng());  // the whole window draws nothing
}
