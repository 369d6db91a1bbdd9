// Windows built in blocks (MotionDataset::windows_of, the statistics
// computed without building windows) against windows built one at a time.
#include "funphase/data/dataset.h"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <functional>

#include "data/data_test_util.h"
#include "funphase/core/error.h"
#include "funphase/data/loaders.h"
#include "funphase/data/synthetic.h"

using namespace funphase;
using namespace funphase::testing;

namespace {

// The statistics the dataset computes without building its windows, against
// the same sums over every train window that window() builds: per topology,
// and the root's pooled over all of them.
struct WindowSumsOfOneTopology {
  torch::Tensor sum6, sq6, root_sum = torch::zeros({3}, torch::kFloat64), root_sq = torch::zeros({3}, torch::kFloat64);
  int64_t frames = 0;
  void add(const torch::Tensor& r6, const torch::Tensor& root) {
    if (!sum6.defined()) {
      sum6 = torch::zeros_like(r6[0]);
      sq6 = torch::zeros_like(r6[0]);
    }
    sum6 += r6.sum(0);
    sq6 += r6.square().sum(0);
    root_sum += root.sum(0);
    root_sq += root.square().sum(0);
    frames += r6.size(0);
  }
};

void expect_root_normalization(const data::RootNormalization& r, const WindowSumsOfOneTopology& sums) {
  const double n = static_cast<double>(sums.frames);
  const torch::Tensor mean = sums.root_sum / n, sd = (sums.root_sq / n - mean.square()).clamp_min(0).sqrt();
  for (int a = 0; a < 3; ++a) {
    EXPECT_NEAR(r.mean[a], mean[a].item<double>(), 1e-9 * (1 + std::abs(mean[a].item<double>())));
    EXPECT_NEAR(r.std[a], std::max(sd[a].item<double>(), 1e-3), 1e-9 * (1 + sd[a].item<double>()));
  }
}

void expect_statistics_of_built_windows(const data::MotionDataset& ds) {
  const auto& stats = ds.stats();
  std::vector<WindowSumsOfOneTopology> topologies(stats.topologies.size());
  WindowSumsOfOneTopology pooled;
  for (const auto& ref : ds.windows(data::Split::Train)) {
    const data::Window w = ds.window(ref);
    const auto t = static_cast<size_t>(stats.topology_of(ds.clips()[static_cast<size_t>(ref.clip)].skeleton));
    const torch::Tensor r6 = w.rot6d.to(torch::kFloat64), root = w.root.to(torch::kFloat64);
    topologies[t].add(r6, root);
    pooled.add(r6.narrow(1, 0, 1), root);  // the root alone: topologies differ in joints
  }
  for (size_t t = 0; t < topologies.size(); ++t) {
    SCOPED_TRACE("topology " + std::to_string(t));
    const WindowSumsOfOneTopology& sums = topologies[t];
    ASSERT_GT(sums.frames, 0);
    const double n = static_cast<double>(sums.frames);
    const torch::Tensor mean6 = sums.sum6 / n;
    const torch::Tensor std6 = (sums.sq6 / n - mean6.square()).clamp_min(0).sqrt().clamp_min(1e-4);
    EXPECT_TRUE(torch::allclose(stats.topologies[t].rot6d_mean.to(torch::kFloat64), mean6, 0, 1e-6));
    EXPECT_TRUE(torch::allclose(stats.topologies[t].rot6d_std.to(torch::kFloat64), std6, 1e-5, 1e-6));
    expect_root_normalization(stats.topologies[t].root, sums);
  }
  expect_root_normalization({stats.root_mean, stats.root_std}, pooled);
}

// Two Bandai Namco takes and a dog clip (two skeletons, facing from the
// hips); empty when ../shared/data lacks any of them.
std::vector<data::Clip> two_bandai_takes_and_a_dog() {
  std::vector<data::Clip> clips;
  for (const auto& file : {bandai1_file(), bandai2_file(), dog_file()}) {
    if (!std::filesystem::is_regular_file(file)) return {};
    for (auto& clip : data::load_clips(file)) clips.push_back(std::move(clip));
  }
  return clips;
}

// Windows of `frames` every `stride` frames, every clip in training; at
// `fps` (0: each clip's own).
data::DatasetOptions all_train(int64_t frames, int64_t stride, double fps = 0) {
  data::DatasetOptions o;
  o.fps = fps;
  o.window_frames = frames;
  o.stride = stride;
  o.val_fraction = 0;
  o.test_fraction = 0;
  return o;
}

// The training windows, window i played at speed_of(i) (1: as recorded) and
// mirrored where mirrored_of(i, its ref) says.
std::vector<data::WindowRef> varied_training_refs(const data::MotionDataset& ds,
                                                  const std::function<double(size_t)>& speed_of,
                                                  const std::function<bool(size_t, const data::WindowRef&)>& mirrored_of) {
  std::vector<data::WindowRef> refs;
  const auto& train = ds.windows(data::Split::Train);
  for (size_t i = 0; i < train.size(); ++i) {
    data::WindowRef ref = train[i];
    const int64_t clip_frames = ds.clips()[static_cast<size_t>(ref.clip)].num_frames();
    if (speed_of(i) != 1.0) ref = data::at_speed(ref, speed_of(i), clip_frames, ds.options().window_frames);
    ref.mirrored = mirrored_of(i, ref);
    refs.push_back(ref);
  }
  return refs;
}

// windows_of(refs) gives, ref by ref, what window() gives alone, to the bit.
void expect_built_together_as_alone(const data::MotionDataset& ds, const std::vector<data::WindowRef>& refs) {
  const std::vector<data::Window> together = ds.windows_of(refs);
  ASSERT_EQ(together.size(), refs.size());
  for (size_t i = 0; i < refs.size(); ++i) {
    SCOPED_TRACE("window " + std::to_string(i));
    const data::Window alone = ds.window(refs[i]);
    EXPECT_TRUE(torch::equal(together[i].rot6d, alone.rot6d));
    EXPECT_TRUE(torch::equal(together[i].root, alone.root));
    EXPECT_TRUE(torch::equal(together[i].positions, alone.positions));
    EXPECT_TRUE(torch::equal(together[i].times, alone.times));
    EXPECT_EQ(together[i].clip_index, alone.clip_index);
    EXPECT_EQ(together[i].start_frame, alone.start_frame);
    EXPECT_EQ(together[i].skeleton_index, alone.skeleton_index);
    EXPECT_EQ(together[i].labels, alone.labels);
  }
}

}  // namespace

// Overlapping windows (stride 1) of clips that turn as they walk, on three
// topologies: every joint's 6D and the root trajectory in each window's own
// canonical frame.
TEST(MotionDataset, StatisticsEqualThoseOfTheBuiltWindows) {
  std::vector<data::Clip> clips;
  for (int i = 0; i < 6; ++i) {
    // Three topologies, one of them a single joint (the root alone).
    const int64_t joints = i % 3 == 0 ? 5 : (i % 3 == 1 ? 3 : 1);
    data::Clip clip = walking_clip("walk" + std::to_string(i), 37 + 5 * i, joints, 0.4 * i, 1.0 + i);
    // The root turns as it goes: each window's facing is its own.
    const torch::Tensor yaw = 0.4 * i + 0.07 * torch::arange(clip.num_frames(), torch::kFloat64);
    clip.rotations.select(1, 0).select(1, 0).copy_((yaw / 2).cos());
    clip.rotations.select(1, 0).select(1, 2).copy_((yaw / 2).sin());
    clips.push_back(clip);
  }
  data::DatasetOptions o;
  o.window_frames = 10;
  o.stride = 1;
  o.val_fraction = 0.2;
  o.test_fraction = 0;
  data::MotionDataset ds(clips, o);
  ASSERT_EQ(ds.stats().topologies.size(), 3u);
  expect_statistics_of_built_windows(ds);
}

// The same on real motion capture (two Bandai Namco takes and a dog clip,
// two topologies), whose facing comes from the hips.
TEST(MotionDataset, StatisticsEqualThoseOfTheBuiltWindowsOnRealClips) {
  const std::vector<data::Clip> clips = two_bandai_takes_and_a_dog();
  if (clips.empty()) GTEST_SKIP() << "the Bandai Namco and dog files of ../shared/data are not there";
  const data::DatasetOptions o = all_train(30, 1, 30);
  data::MotionDataset ds(clips, o);
  ASSERT_EQ(ds.stats().topologies.size(), 2u);
  expect_statistics_of_built_windows(ds);
}

// A batch's windows built together are the ones window() builds alone, to
// the bit: played at other speeds, mirrored, both, and neither, on two
// skeletons (two Bandai Namco takes and a dog clip).
TEST(MotionDataset, WindowsBuiltTogetherAreTheWindowsBuiltAlone) {
  const std::vector<data::Clip> clips = two_bandai_takes_and_a_dog();
  if (clips.empty()) GTEST_SKIP() << "the Bandai Namco and dog files of ../shared/data are not there";
  data::MotionDataset ds(clips, all_train(30, 4, 30));
  const std::vector<data::WindowRef> refs = varied_training_refs(
      ds, [](size_t i) { return i % 2 == 0 ? 1.0 : (i % 4 == 1 ? 0.91 : 1.08); },
      // The dog's joint names say no side: only the humans are mirrored.
      [&](size_t i, const data::WindowRef& ref) {
        return i % 5 < 2 && ds.skeleton_index_of(ref.clip) == ds.skeleton_index_of(0);
      });
  ASSERT_GT(refs.size(), 20u);
  expect_built_together_as_alone(ds, refs);
  // A bad ref anywhere is refused before any window is built, as window() refuses it.
  std::vector<data::WindowRef> bad = refs;
  bad.back().start = ds.clips()[static_cast<size_t>(bad.back().clip)].num_frames();
  EXPECT_THROW(ds.windows_of(bad), Error);
}

// The same on the synthetic gaits, which are always there: one topology
// on two skeletons (a second actor, its bones a little longer), several
// windows of each per call.
TEST(MotionDataset, SyntheticWindowsBuiltTogetherAreTheWindowsBuiltAlone) {
  std::vector<data::Clip> clips;
  for (size_t s = 0; s < 3; ++s) clips.push_back(data::synthesize_gait(data::default_gait_styles().at(s), 3.0, 30.0, 11 + s));
  clips.push_back(data::synthesize_gait(data::default_gait_styles().at(0), 3.0, 30.0, 21));
  for (auto& offset : clips.back().skeleton.offsets)
    for (auto& value : offset) value *= 1.1;
  data::MotionDataset ds(clips, all_train(20, 5));
  ASSERT_EQ(ds.skeletons().size(), 2u);
  expect_built_together_as_alone(
      ds, varied_training_refs(
              ds, [](size_t i) { return i % 3 != 1 ? 1.0 : (i % 2 ? 0.87 : 1.12); },
              [](size_t i, const data::WindowRef&) { return i % 4 < 2; }));
}

