// Continuous decoder queries: the interpolated truth between frames.
#include "funphase/train/query_targets.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <torch/torch.h>

#include "funphase/data/batch.h"
#include "funphase/data/synthetic.h"
#include "funphase/motion/kinematics.h"
#include "funphase/motion/rotation.h"
#include "data/data_test_util.h"

using namespace funphase;
using namespace funphase::train;

namespace {

data::MotionDataset walk_dataset() {
  data::SyntheticOptions s;
  s.clips_per_style = 1;
  s.seconds = 2.0;
  s.fps = 30.0;
  data::DatasetOptions d;
  d.window_frames = 30;
  d.stride = 15;
  d.val_fraction = 0;
  d.test_fraction = 0;
  return data::MotionDataset(data::synthetic_dataset(s), d);
}

data::Batch first_windows(const data::MotionDataset& dataset, size_t count) {
  const auto& all = dataset.windows(data::Split::Train);
  std::vector<data::WindowRef> refs(all.begin(), all.begin() + static_cast<std::ptrdiff_t>(std::min(count, all.size())));
  return data::make_batch(dataset, refs, torch::kCPU);
}

}  // namespace

TEST(QueryTargets, ContinuousQueriesAreSortedAndInsideTheWindow) {
  std::mt19937_64 rng(3);
  auto q = continuous_queries(rng, 30, 200);
  ASSERT_EQ(q.count(), 200);
  auto at = q.lower.to(torch::kFloat32) + q.weight;
  EXPECT_TRUE((at.slice(0, 1) >= at.slice(0, 0, 199)).all().item<bool>());
  EXPECT_GE(q.lower.min().item<int64_t>(), 0);
  EXPECT_LE(q.lower.max().item<int64_t>(), 28);  // lower + 1 is always a frame
  EXPECT_GE(q.weight.min().item<float>(), 0.0f);
  EXPECT_LE(q.weight.max().item<float>(), 1.0f);
  EXPECT_FALSE(q.on_grid());
  // Spread over the whole window: both halves get queries.
  EXPECT_GT((at < 14.5).sum().item<int64_t>(), 50);
  EXPECT_GT((at > 14.5).sum().item<int64_t>(), 50);
}

TEST(QueryTargets, OnTheGridTheyAreTheBatchItself) {
  auto dataset = walk_dataset();
  auto batch = first_windows(dataset, 3);
  auto frames = torch::tensor({0, 4, 17, 29}, torch::kInt64);
  auto t = query_targets(batch, grid_queries(frames), dataset.skeletons());
  EXPECT_TRUE(torch::equal(t.rot6d, batch.rot6d.index_select(1, frames)));
  EXPECT_TRUE(torch::equal(t.positions, batch.positions.index_select(1, frames)));
  EXPECT_TRUE(torch::equal(t.times, batch.times.index_select(1, frames)));
}

TEST(QueryTargets, BetweenFramesTheyInterpolateAndKeepTheBones) {
  auto dataset = walk_dataset();
  auto batch = first_windows(dataset, 2);
  // Weight 0 and 1 land on frames 5 and 6; 0.5 halfway.
  QueryFrames q{torch::tensor({5, 5, 5}, torch::kInt64), torch::tensor({0.0f, 0.5f, 1.0f})};
  auto t = query_targets(batch, q, dataset.skeletons());
  // FK between frames reproduces the batch's own positions on the frames.
  EXPECT_TRUE(torch::allclose(t.positions.select(1, 0), batch.positions.select(1, 5), 1e-3, 1e-3));
  EXPECT_TRUE(torch::allclose(t.positions.select(1, 2), batch.positions.select(1, 6), 1e-3, 1e-3));
  EXPECT_TRUE(torch::allclose(t.rot6d.select(1, 2), batch.rot6d.select(1, 6), 1e-4, 1e-4));
  // Times and root are linear.
  EXPECT_NEAR(t.times[0][1].item<float>(), 5.5f / 30.0f, 1e-6);
  auto root_mid = 0.5 * (batch.root.select(1, 5) + batch.root.select(1, 6));
  EXPECT_TRUE(torch::allclose(t.root.select(1, 1), root_mid, 1e-4, 1e-4));
  // Halfway: each rotation is half the geodesic way from frame 5 to frame 6.
  auto m5 = motion::sixd_to_matrix(batch.rot6d.select(1, 5)), m6 = motion::sixd_to_matrix(batch.rot6d.select(1, 6));
  auto mid = motion::sixd_to_matrix(t.rot6d.select(1, 1));
  auto whole = motion::geodesic_angle(m5, m6), first = motion::geodesic_angle(m5, mid), second = motion::geodesic_angle(mid, m6);
  EXPECT_TRUE(torch::allclose(first, 0.5 * whole, 1e-4, 1e-4));
  EXPECT_TRUE(torch::allclose(second, 0.5 * whole, 1e-4, 1e-4));
  // Bone lengths between frames are the skeleton's (linear interpolation of
  // positions would shorten them on a swinging limb).
  const auto& parents = dataset.skeletons()[0].parents;
  for (size_t j = 1; j < parents.size(); ++j) {
    auto bone = (t.positions.select(2, static_cast<int64_t>(j)) - t.positions.select(2, parents[j])).norm(2, -1);
    auto rest = batch.offsets.select(1, static_cast<int64_t>(j)).norm(2, -1).unsqueeze(1).expand_as(bone);
    EXPECT_TRUE(torch::allclose(bone, rest, 1e-3, 1e-3)) << "joint " << j;
  }
}

TEST(QueryTargets, MixedSkeletonsKeepTheirOwnKinematics) {
  // Two skeletons of 5 and 7 joints in one batch: the 5-joint windows are
  // padded to 7. On the frames, FK between frames must give each window's
  // own positions on its real joints.
  std::vector<data::Clip> clips = {funphase::testing::walking_clip("short", 40, 5, 0.3, 2.0),
                                   funphase::testing::walking_clip("long", 40, 7, -0.5, 3.0)};
  data::DatasetOptions d;
  d.window_frames = 20;
  d.stride = 10;
  d.val_fraction = 0;
  d.test_fraction = 0;
  data::MotionDataset dataset(clips, d);
  ASSERT_EQ(dataset.skeletons().size(), 2u);
  const auto& all = dataset.windows(data::Split::Train);
  std::vector<data::WindowRef> refs;
  for (int64_t clip : {0, 1}) {  // the first window of each clip
    auto it = std::find_if(all.begin(), all.end(), [&](const data::WindowRef& r) { return r.clip == clip; });
    ASSERT_NE(it, all.end());
    refs.push_back(*it);
  }
  ASSERT_EQ(refs.size(), 2u);
  auto batch = data::make_batch(dataset, refs, torch::kCPU);
  ASSERT_EQ(batch.rot6d.size(2), 7);
  QueryFrames q{torch::tensor({3, 3, 11}, torch::kInt64), torch::tensor({0.0f, 1.0f, 0.25f})};
  auto t = query_targets(batch, q, dataset.skeletons());
  auto mask = batch.joint_mask.unsqueeze(1).unsqueeze(-1).to(torch::kFloat32);  // [B,1,J,1]
  auto on3 = (t.positions.select(1, 0) - batch.positions.select(1, 3)).unsqueeze(1) * mask;
  auto on4 = (t.positions.select(1, 1) - batch.positions.select(1, 4)).unsqueeze(1) * mask;
  EXPECT_LT(on3.abs().max().item<float>(), 1e-3);
  EXPECT_LT(on4.abs().max().item<float>(), 1e-3);
  // Between frames the real joints lie between their neighbours' positions
  // (smooth motion, a quarter of a frame): within the two frames' spread.
  auto a = batch.positions.select(1, 11), b = batch.positions.select(1, 12);
  auto mid = t.positions.select(1, 2);
  auto spread = (a - b).norm(2, -1) + 1e-3;
  auto off = torch::min((mid - a).norm(2, -1), (mid - b).norm(2, -1));
  EXPECT_TRUE(((off <= spread) | ~batch.joint_mask).all().item<bool>());
}
