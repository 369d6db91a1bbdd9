#include "funphase/data/batch.h"

#include <gtest/gtest.h>

#include "data/data_test_util.h"
#include "funphase/core/error.h"

using namespace funphase;
using namespace funphase::testing;

TEST(MakeBatch, RejectsEmptyAndForeignRefs) {
  std::vector<data::Clip> clips{walking_clip("a", 20, 4, 0.0, 1.0)};
  data::DatasetOptions o;
  o.window_frames = 8;
  data::MotionDataset ds(clips, o);
  EXPECT_THROW(data::make_batch(ds, {}, torch::kCPU), Error);
  EXPECT_THROW(data::make_batch(ds, {{3, 0}}, torch::kCPU), Error);
}

TEST(MakeBatch, PadsMixedSkeletonsAndMatchesWindows) {
  std::vector<data::Clip> clips{walking_clip("big", 20, 6, 0.4, 2.0), walking_clip("small", 20, 4, -0.9, 1.0)};
  clips[0].labels["style"] = "proud";
  data::DatasetOptions o;
  o.window_frames = 8;
  o.stride = 4;
  o.val_fraction = 0;
  o.test_fraction = 0;
  data::MotionDataset ds(clips, o);
  std::vector<data::WindowRef> refs{{1, 4}, {0, 8}};
  data::Batch b = data::make_batch(ds, refs, torch::kCPU);
  EXPECT_EQ(b.size(), 2);
  ASSERT_EQ(b.rot6d.sizes(), (std::vector<int64_t>{2, 8, 6, 6}));
  ASSERT_EQ(b.positions.sizes(), (std::vector<int64_t>{2, 8, 6, 3}));
  ASSERT_EQ(b.root.sizes(), (std::vector<int64_t>{2, 8, 3}));
  ASSERT_EQ(b.times.sizes(), (std::vector<int64_t>{2, 8}));
  ASSERT_EQ(b.offsets.sizes(), (std::vector<int64_t>{2, 6, 3}));
  // Masks: 4 real joints then 2 padded for the small skeleton, all 6 for the big one.
  EXPECT_TRUE(torch::equal(b.joint_mask, torch::tensor({{1, 1, 1, 1, 0, 0}, {1, 1, 1, 1, 1, 1}}).to(torch::kBool)));
  // Padding: identity 6D, zero positions and offsets.
  torch::Tensor identity = torch::tensor({1.0f, 0.0f, 0.0f, 0.0f, 1.0f, 0.0f});
  EXPECT_TRUE(torch::equal(b.rot6d[0].slice(1, 4), identity.expand({8, 2, 6})));
  EXPECT_EQ(b.positions[0].slice(1, 4).abs().sum().item<float>(), 0.0f);
  EXPECT_EQ(b.offsets[0].slice(0, 4).abs().sum().item<float>(), 0.0f);
  // Values are the windows'.
  for (int i = 0; i < 2; ++i) {
    data::Window w = ds.window(refs[i]);
    const int64_t j = w.rot6d.size(1);
    EXPECT_TRUE(torch::equal(b.rot6d[i].slice(1, 0, j), w.rot6d));
    EXPECT_TRUE(torch::equal(b.positions[i].slice(1, 0, j), w.positions));
    EXPECT_TRUE(torch::equal(b.root[i], w.root));
    EXPECT_TRUE(torch::equal(b.times[i], w.times));
    EXPECT_TRUE(torch::equal(b.offsets[i].slice(0, 0, j), ds.skeletons()[w.skeleton_index].offset_tensor()));
    EXPECT_EQ(b.skeleton_index[i].item<int64_t>(), w.skeleton_index);
  }
  EXPECT_EQ(b.skeleton_index[0].item<int64_t>(), 1);
  // Each window's root is normalised with its own skeleton's statistics.
  for (int i = 0; i < 2; ++i) {
    const auto r = ds.stats().root_of(ds.skeletons()[static_cast<size_t>(b.skeleton_index[i].item<int64_t>())]);
    for (int a = 0; a < 3; ++a) {
      EXPECT_NEAR(b.root_mean[i][0][a].item<double>(), r.mean[a], 1e-4);
      EXPECT_NEAR(b.root_normalized[i][3][a].item<double>(), (b.root[i][3][a].item<double>() - r.mean[a]) / r.std[a],
                  1e-4);
    }
  }
  const auto small = ds.stats().root_of(ds.skeletons()[0]), big = ds.stats().root_of(ds.skeletons()[1]);
  EXPECT_NE(small.mean, big.mean);  // two topologies, two normalisations
  // Labels: the small clip has none (-1), the big one "proud" (index 0 of its vocabulary).
  ASSERT_EQ(b.labels.count("style"), 1u);
  EXPECT_EQ(b.labels["style"][0].item<int64_t>(), -1);
  EXPECT_EQ(b.labels["style"][1].item<int64_t>(), 0);
}
