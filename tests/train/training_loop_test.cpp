// Shared training-loop pieces: per-step generators, index sampling and the
// encoder's input subsampling.
#include "funphase/train/training_loop.h"

#include <gtest/gtest.h>
#include <torch/torch.h>

#include <set>
#include <string>

#include "funphase/core/error.h"
#include "funphase/data/synthetic.h"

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

TEST(TrainingLoop, TrainingWindowsOrTheReasonThereAreNone) {
  funphase::data::SyntheticOptions s;
  s.clips_per_style = 2;
  s.seconds = 3.0;
  s.fps = 30.0;
  funphase::data::DatasetOptions d;
  d.window_frames = 30;
  d.stride = 15;
  funphase::data::MotionDataset fits(funphase::data::synthetic_dataset(s), d);
  EXPECT_EQ(funphase::train::training_windows(fits).size(), fits.windows(funphase::data::Split::Train).size());
  EXPECT_FALSE(funphase::train::training_windows(fits).empty());
  d.window_frames = 120;  // 4 s: longer than every 3-s clip
  funphase::data::MotionDataset too_short(funphase::data::synthetic_dataset(s), d);
  try {
    funphase::train::training_windows(too_short);
    ADD_FAILURE() << "no error";
  } catch (const funphase::Error& e) {
    EXPECT_EQ(std::string(e.what()), "no training windows: every train clip is shorter than 120 frames");
  }
}
