#include "funphase/data/dataset.h"

#include <gtest/gtest.h>

#include <cmath>
#include <set>

#include <nlohmann/json.hpp>

#include "data/data_test_util.h"
#include "funphase/core/atomic_file.h"
#include "funphase/core/error.h"
#include "funphase/motion/kinematics.h"
#include "funphase/motion/rotation.h"

using namespace funphase;
using namespace funphase::testing;

namespace {

std::vector<data::Clip> many_clips(int n, int64_t frames = 40) {
  std::vector<data::Clip> clips;
  for (int i = 0; i < n; ++i) {
    clips.push_back(walking_clip("clip" + std::to_string(i), frames, 5, 0.3 * i, 1.0 + i));
    clips.back().labels["style"] = i % 2 ? "odd" : "even";
  }
  return clips;
}

data::DatasetOptions small_options() {
  data::DatasetOptions o;
  o.window_frames = 10;
  o.stride = 5;
  return o;
}

}  // namespace

TEST(DatasetOptions, RejectsBadValues) {
  data::DatasetOptions o;
  EXPECT_NO_THROW(data::validate_dataset_options(o));
  o.window_frames = 1;
  EXPECT_THROW(data::validate_dataset_options(o), Error);
  o = {};
  o.stride = 0;
  EXPECT_THROW(data::validate_dataset_options(o), Error);
  o = {};
  o.val_fraction = 0.6;
  o.test_fraction = 0.4;
  EXPECT_THROW(data::validate_dataset_options(o), Error);
  o = {};
  o.fps = -1;
  EXPECT_THROW(data::validate_dataset_options(o), Error);
}

TEST(SplitClips, SeededCountsAndDeterminism) {
  auto clips = many_clips(20, 3);
  data::DatasetOptions o;
  o.seed = 3;
  auto a = data::split_clips(clips, o), b = data::split_clips(clips, o);
  EXPECT_EQ(a, b);
  EXPECT_EQ(std::count(a.begin(), a.end(), data::Split::Test), 2);
  EXPECT_EQ(std::count(a.begin(), a.end(), data::Split::Val), 2);
  EXPECT_EQ(std::count(a.begin(), a.end(), data::Split::Train), 16);
  o.seed = 4;
  EXPECT_NE(data::split_clips(clips, o), a);
  // A tiny set keeps a training clip.
  auto two = many_clips(2, 3);
  o.val_fraction = 0.4;
  o.test_fraction = 0.4;
  auto s = data::split_clips(two, o);
  EXPECT_EQ(std::count(s.begin(), s.end(), data::Split::Train), 1);
}

TEST(SplitClips, PredefinedTestListWinsAndValComesFromTheRest) {
  auto clips = many_clips(12, 3);
  for (int i = 0; i < 12; ++i) clips[i].predefined_split = i < 3 ? "test" : "train";
  data::DatasetOptions o;
  o.val_fraction = 0.2;  // of the 9 others: round(1.8) = 2
  o.test_fraction = 0.5; // unused
  for (uint64_t seed : {0, 1, 2}) {
    o.seed = seed;
    auto s = data::split_clips(clips, o);
    for (int i = 0; i < 3; ++i) EXPECT_EQ(s[i], data::Split::Test);
    EXPECT_EQ(std::count(s.begin(), s.end(), data::Split::Test), 3);
    EXPECT_EQ(std::count(s.begin(), s.end(), data::Split::Val), 2);
  }
}

TEST(SplitClips, PredefinedValIsKeptAndNoMoreIsDrawn) {
  auto clips = many_clips(6, 3);
  const char* marks[6] = {"train", "val", "test", "train", "train", ""};
  for (int i = 0; i < 6; ++i) clips[i].predefined_split = marks[i];
  data::DatasetOptions o;
  o.val_fraction = 0.5;  // would draw 2 of the 4 others; the list's "val" wins
  auto s = data::split_clips(clips, o);
  EXPECT_EQ(s, (std::vector<data::Split>{data::Split::Train, data::Split::Val, data::Split::Test, data::Split::Train,
                                         data::Split::Train, data::Split::Train}));
}

TEST(SplitInTime, CutsEveryClipIntoTrainValTestInOrder) {
  auto clips = many_clips(2, 100);
  clips[0].predefined_split = "test";  // replaced by the cut
  data::DatasetOptions o;
  o.val_fraction = 0.1;
  o.test_fraction = 0.25;  // round(25) test, round(10) val, 65 train
  EXPECT_EQ(data::split_clips_in_time(clips, o).size(), 2u);  // off: unchanged
  o.split_in_time = true;
  auto parts = data::split_clips_in_time(clips, o);
  ASSERT_EQ(parts.size(), 6u);
  const int64_t first[3] = {0, 65, 75}, count[3] = {65, 10, 25};
  const char* names[3] = {"train", "val", "test"};
  for (int c = 0; c < 2; ++c) {
    for (int k = 0; k < 3; ++k) {
      const auto& part = parts[static_cast<size_t>(3 * c + k)];
      EXPECT_EQ(part.name, clips[c].name + "#" + names[k]);
      EXPECT_EQ(part.predefined_split, names[k]);
      ASSERT_EQ(part.num_frames(), count[k]);
      EXPECT_TRUE(torch::equal(part.rotations, clips[c].rotations.narrow(0, first[k], count[k])));
      EXPECT_TRUE(torch::equal(part.root_positions, clips[c].root_positions.narrow(0, first[k], count[k])));
      EXPECT_EQ(part.labels, clips[c].labels);
    }
  }
  // No val share: two parts a clip. split_clips keeps them as cut.
  o.val_fraction = 0;
  parts = data::split_clips_in_time(clips, o);
  ASSERT_EQ(parts.size(), 4u);
  EXPECT_EQ(data::split_clips(parts, o),
            (std::vector<data::Split>{data::Split::Train, data::Split::Test, data::Split::Train, data::Split::Test}));
}

TEST(SplitInTime, DatasetWindowsComeFromTheirPartOnly) {
  auto clips = many_clips(1, 100);
  auto o = small_options();
  o.val_fraction = 0.2;
  o.test_fraction = 0.2;
  o.split_in_time = true;
  data::MotionDataset ds(clips, o);
  ASSERT_EQ(ds.clips().size(), 3u);
  // 60 train frames: starts 0..50 (11); 20 val / test frames: starts 0, 5, 10 (3 each).
  EXPECT_EQ(ds.windows(data::Split::Train).size(), 11u);
  EXPECT_EQ(ds.windows(data::Split::Val).size(), 3u);
  EXPECT_EQ(ds.windows(data::Split::Test).size(), 3u);
  for (const auto& ref : ds.windows(data::Split::Test)) EXPECT_EQ(ds.clips()[ref.clip].name, "clip0#test");
}

TEST(MotionDataset, WindowsStayInsideTheirClipsSplit) {
  auto clips = many_clips(10, 40);
  clips[4] = walking_clip("short", 9, 5, 0.0, 1.0);  // shorter than a window: no windows
  data::MotionDataset ds(clips, small_options());
  int64_t total = 0;
  for (auto split : {data::Split::Train, data::Split::Val, data::Split::Test}) {
    for (const auto& ref : ds.windows(split)) {
      EXPECT_EQ(ds.split_of(ref.clip), split);
      EXPECT_NE(ref.clip, 4);
      EXPECT_LE(ref.start + 10, ds.clips()[ref.clip].num_frames());
      EXPECT_EQ(ref.start % 5, 0);
    }
    total += static_cast<int64_t>(ds.windows(split).size());
  }
  EXPECT_EQ(total, 9 * 7);  // starts 0, 5, ..., 30 in each 40-frame clip
}

TEST(MotionDataset, WindowIsCanonicalAndConsistent) {
  auto clips = many_clips(3, 40);
  data::MotionDataset ds(clips, small_options());
  data::WindowRef ref{2, 15};
  data::Window w = ds.window(ref);
  ASSERT_EQ(w.rot6d.sizes(), (std::vector<int64_t>{10, 5, 6}));
  ASSERT_EQ(w.positions.sizes(), (std::vector<int64_t>{10, 5, 3}));
  EXPECT_NEAR(w.root[0][0].item<double>(), 0.0, 1e-4);
  EXPECT_NEAR(w.root[0][2].item<double>(), 0.0, 1e-4);
  EXPECT_NEAR(w.root[0][1].item<double>(), 90.0, 1e-4);
  EXPECT_NEAR(w.times[9].item<double>(), 9.0 / 30.0, 1e-6);
  EXPECT_EQ(w.labels.at("style"), "even");
  // Clip 2 walks along its facing direction at 3 cm/frame: canonically along +Z.
  EXPECT_NEAR(w.root[9][2].item<double>(), 27.0, 1e-3);
  EXPECT_NEAR(w.root[9][0].item<double>(), 0.0, 1e-3);
  // Non-root rotations are the clip's own; positions are FK of the window's rotations.
  torch::Tensor local = motion::matrix_to_6d(motion::quat_to_matrix(clips[2].rotations.slice(0, 15, 25)));
  EXPECT_TRUE(torch::allclose(w.rot6d.slice(1, 1), local.slice(1, 1), 0, 1e-6));
  torch::Tensor fk = motion::forward_kinematics(motion::sixd_to_matrix(w.rot6d), w.root, clips[2].skeleton).positions;
  EXPECT_TRUE(torch::allclose(fk, w.positions, 0, 1e-3));
  EXPECT_THROW(ds.window({2, 31}), Error);
  EXPECT_THROW(ds.window({7, 0}), Error);
}

TEST(MotionDataset, AWindowAtSpeedTwoIsEveryOtherFrameAndBetweenFramesIsInterpolated) {
  auto clips = many_clips(3, 40);
  data::MotionDataset ds(clips, small_options());
  const data::Window as_recorded = ds.window({2, 10});
  // Speed 2 from frame 10: window frame i is clip frame 10 + 2i, canonical in
  // the same frame (the first frame is the same), still i / fps seconds in.
  const data::Window fast = ds.window({2, 10, 2.0});
  for (int64_t i = 0; i < 5; ++i) {
    EXPECT_TRUE(torch::allclose(fast.rot6d[i], as_recorded.rot6d[2 * i], 0, 1e-5)) << i;
    EXPECT_TRUE(torch::allclose(fast.root[i], as_recorded.root[2 * i], 0, 1e-4)) << i;
    EXPECT_TRUE(torch::allclose(fast.positions[i], as_recorded.positions[2 * i], 0, 1e-3)) << i;
  }
  EXPECT_TRUE(torch::equal(fast.times, as_recorded.times));
  // Speed 1.5: frame 1 sits halfway between clip frames 11 and 12 (the root is linear there).
  const data::Window between = ds.window({2, 10, 1.5});
  EXPECT_TRUE(torch::allclose(between.root[1], (as_recorded.root[1] + as_recorded.root[2]) / 2, 0, 1e-4));
  torch::Tensor fk =
      motion::forward_kinematics(motion::sixd_to_matrix(between.rot6d), between.root, clips[2].skeleton).positions;
  EXPECT_TRUE(torch::allclose(fk, between.positions, 0, 1e-3));
  // 10 + 9 · 3.5 = 41.5 is past the clip's last frame (39).
  EXPECT_THROW(ds.window({2, 10, 3.5}), Error);
  EXPECT_THROW(ds.window({2, 10, 0.0}), Error);
}

TEST(MotionDataset, AtSpeedMovesTheStartBackUntilTheWindowFits) {
  // A clip of 100 frames, windows of 30 (their last frame 29 · speed after the start).
  const data::WindowRef ref{3, 80};
  const data::WindowRef slow = data::at_speed(ref, 0.5, 100, 30);  // 80 + 14.5 fits
  EXPECT_EQ(slow.start, 80);
  EXPECT_EQ(slow.speed, 0.5);
  const data::WindowRef fast = data::at_speed(ref, 1.5, 100, 30);  // 99 - 43.5 = 55.5
  EXPECT_EQ(fast.clip, 3);
  EXPECT_EQ(fast.start, 55);
  EXPECT_EQ(fast.speed, 1.5);
  const data::WindowRef too_fast = data::at_speed(ref, 5.0, 100, 30);  // even from 0: 145 > 99
  EXPECT_EQ(too_fast.start, 0);
  EXPECT_DOUBLE_EQ(too_fast.speed, 99.0 / 29.0);
  EXPECT_THROW(data::at_speed(ref, 0.0, 100, 30), Error);
  EXPECT_THROW(data::at_speed(ref, std::nan(""), 100, 30), Error);
}

TEST(MotionDataset, ResamplesToTheRequestedFps) {
  auto clips = many_clips(2, 31);
  auto o = small_options();
  o.fps = 60;
  data::MotionDataset ds(clips, o);
  EXPECT_EQ(ds.clips()[0].num_frames(), 61);
  EXPECT_DOUBLE_EQ(ds.clips()[0].fps, 60.0);
  data::Window w = ds.window({0, 0});
  EXPECT_NEAR(w.times[1].item<double>(), 1.0 / 60.0, 1e-7);
}

TEST(MotionDataset, StatisticsAreOverTrainWindowsOnly) {
  auto clips = many_clips(10, 30);
  data::MotionDataset ds(clips, small_options());
  torch::Tensor roots = torch::cat([&] {
    std::vector<torch::Tensor> r;
    for (const auto& ref : ds.windows(data::Split::Train)) r.push_back(ds.window(ref).root.to(torch::kFloat64));
    return r;
  }());
  const auto& stats = ds.stats();
  for (int a = 0; a < 3; ++a) {
    EXPECT_NEAR(stats.root_mean[a], roots.select(1, a).mean().item<double>(), 1e-6);
    double sd = roots.select(1, a).std(/*unbiased=*/false).item<double>();
    EXPECT_NEAR(stats.root_std[a], std::max(sd, 1e-3), 1e-6);
  }
  ASSERT_EQ(stats.topologies.size(), 1u);
  // Every window starts at x = z = 0, the root's 6D at frame 0 is the identity: the mean is near it.
  EXPECT_EQ(stats.topologies[0].rot6d_mean.sizes(), (std::vector<int64_t>{5, 6}));
  EXPECT_TRUE((stats.topologies[0].rot6d_std >= 1e-4).all().item<bool>());
  EXPECT_EQ(ds.label_index("style", "odd"), 1);
  EXPECT_EQ(ds.label_index("style", "even"), 0);
  EXPECT_EQ(ds.label_index("style", "purple"), -1);
  EXPECT_EQ(ds.label_index("mood", "odd"), -1);
}

TEST(MotionDataset, KeepsOneSkeletonPerTopologyAndOffsets) {
  auto clips = many_clips(4, 20);
  clips[1].skeleton.offsets[3] = {0, 13, 1};  // another actor
  clips.push_back(walking_clip("small", 20, 3, 0.0, 1.0));
  data::MotionDataset ds(clips, small_options());
  ASSERT_EQ(ds.skeletons().size(), 3u);
  EXPECT_EQ(ds.skeleton_index_of(0), 0);
  EXPECT_EQ(ds.skeleton_index_of(1), 1);
  EXPECT_EQ(ds.skeleton_index_of(2), 0);
  EXPECT_EQ(ds.skeleton_index_of(4), 2);
  EXPECT_EQ(ds.max_joints(), 5);
  EXPECT_EQ(ds.stats().topologies.size(), 2u);
}

TEST(DatasetMeta, SavesAndLoadsExactly) {
  auto clips = many_clips(6, 30);
  auto o = small_options();
  o.seed = 17;
  data::MotionDataset ds(clips, o);
  auto dir = temp_dir("dataset_meta");
  data::save_dataset_meta(dir, ds.meta());
  data::DatasetMeta back = data::load_dataset_meta(dir);
  EXPECT_EQ(back.options.seed, 17u);
  EXPECT_EQ(back.options.window_frames, 10);
  EXPECT_EQ(back.options.stride, 5);
  EXPECT_FALSE(back.options.split_in_time);
  // Every option survives the JSON form; old files without split_in_time read as false.
  o.split_in_time = true;
  o.val_fraction = 0.25;
  auto j = data::dataset_options_to_json(o);
  auto again = data::dataset_options_from_json(j);
  EXPECT_TRUE(again.split_in_time);
  EXPECT_EQ(again.val_fraction, 0.25);
  EXPECT_EQ(again.seed, 17u);
  j.erase("split_in_time");
  EXPECT_FALSE(data::dataset_options_from_json(j).split_in_time);
  // Read strictly: a fraction where an integer belongs and an unknown key
  // are errors naming the key, not a truncation and a silent default.
  auto bad = j;
  bad["stride"] = 8.9;
  EXPECT_THROW(data::dataset_options_from_json(bad), Error);
  bad = j;
  bad["strid"] = 8;
  EXPECT_THROW(data::dataset_options_from_json(bad), Error);
  EXPECT_EQ(back.stats.root_mean, ds.stats().root_mean);
  EXPECT_EQ(back.stats.root_std, ds.stats().root_std);
  ASSERT_EQ(back.stats.topologies.size(), 1u);
  EXPECT_EQ(back.stats.topologies[0].names, ds.stats().topologies[0].names);
  EXPECT_TRUE(torch::equal(back.stats.topologies[0].rot6d_mean, ds.stats().topologies[0].rot6d_mean));
  EXPECT_TRUE(torch::equal(back.stats.topologies[0].rot6d_std, ds.stats().topologies[0].rot6d_std));
  EXPECT_EQ(back.label_values, ds.label_values());
  // Reusing the meta reproduces the statistics on other clips.
  data::MotionDataset eval(many_clips(2, 30), o, &back);
  EXPECT_EQ(eval.stats().root_mean, ds.stats().root_mean);
  std::filesystem::remove_all(dir);
}

TEST(DatasetMeta, MalformedFileNamesIt) {
  auto dir = temp_dir("dataset_meta_bad");
  EXPECT_THROW(data::load_dataset_meta(dir), InputError);  // missing
  write_text_atomically(dir / "dataset_meta.json", "{\"format\": \"funphase-dataset-meta\", \"version\": 1}");
  try {
    data::load_dataset_meta(dir);
    FAIL() << "expected an error";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("dataset_meta.json"), std::string::npos);
  }
  write_text_atomically(dir / "dataset_meta.json",
                        "{\"format\": \"funphase-dataset-meta\", \"version\": 1, \"options\": {\"stride\": 8.9}}");
  try {
    data::load_dataset_meta(dir);
    FAIL() << "expected an error";
  } catch (const InputError& e) {  // the file and the key
    EXPECT_NE(std::string(e.what()).find("dataset_meta.json"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("options.stride: expected an integer"), std::string::npos) << e.what();
  }
  write_text_atomically(dir / "dataset_meta.json", "{not json");
  EXPECT_THROW(data::load_dataset_meta(dir), InputError);
  std::filesystem::remove_all(dir);
}

TEST(DatasetMeta, AResumeOnOtherDataIsRefusedWithWhatChanged) {
  auto dir = temp_dir("dataset_meta_same");
  data::MotionDataset ds(many_clips(10), small_options());
  data::save_dataset_meta(dir, ds.meta());
  EXPECT_NO_THROW(data::check_same_dataset(dir, data::MotionDataset(many_clips(10), small_options()).meta(), "d"));
  auto message = [&](const data::MotionDataset& other) {
    return error_message([&] { data::check_same_dataset(dir, other.meta(), "my_data"); });
  };
  auto changed = many_clips(10);
  changed[3] = walking_clip("clip3", 40, 5, 0.9, 7.0);  // one clip re-recorded: other statistics
  changed[3].labels["style"] = "odd";
  const std::string stats = message(data::MotionDataset(changed, small_options()));
  EXPECT_NE(stats.find("dataset_meta.json: my_data is not the data this run was trained on: the normalisation "
                       "statistics"),
            std::string::npos)
      << stats;
  auto other_options = small_options();
  other_options.stride = 3;
  EXPECT_NE(message(data::MotionDataset(many_clips(10), other_options)).find("the dataset options differ"),
            std::string::npos);
  auto relabelled = many_clips(10);
  for (auto& c : relabelled) c.labels["style"] = c.labels["style"] == "even" ? "pair" : "impair";
  EXPECT_NE(message(data::MotionDataset(relabelled, small_options())).find("the label values differ"),
            std::string::npos);
  // One root coordinate of one frame moved by a micrometre: the statistics
  // stay within their tolerance, the fingerprint does not.
  auto touched = many_clips(10);
  touched[4].root_positions[7][0] += 1e-4f;
  const data::MotionDataset touched_set(touched, small_options());
  const std::string clips = message(touched_set);
  EXPECT_NE(clips.find("the clips (10 now, 10 then; their fingerprint " + touched_set.meta().clip_fingerprint +
                       " against " + ds.meta().clip_fingerprint),
            std::string::npos)
      << clips;
  EXPECT_NE(touched_set.meta().clip_fingerprint, ds.meta().clip_fingerprint);
  // Metadata written before fingerprints were kept is checked on what it has.
  auto old = nlohmann::json::parse(read_file(dir / "dataset_meta.json"));
  ASSERT_TRUE(old.contains("clips"));
  old.erase("clips");
  write_text_atomically(dir / "dataset_meta.json", old.dump());
  EXPECT_NO_THROW(data::check_same_dataset(dir, touched_set.meta(), "d"));
}

TEST(DatasetMeta, TheClipFingerprintIsTheSameForTheSameClipsAndReadsBack) {
  const auto a = data::clips_fingerprint(many_clips(3)), b = data::clips_fingerprint(many_clips(3));
  EXPECT_EQ(a, b);
  EXPECT_EQ(a.size(), 16u);
  auto renamed = many_clips(3);
  renamed[1].name += "x";
  EXPECT_NE(data::clips_fingerprint(renamed), a);
  EXPECT_NE(data::clips_fingerprint(many_clips(2)), a);
  auto dir = temp_dir("dataset_meta_fingerprint");
  data::MotionDataset ds(many_clips(10), small_options());
  data::save_dataset_meta(dir, ds.meta());
  const auto back = data::load_dataset_meta(dir);
  EXPECT_EQ(back.clip_count, 10);
  EXPECT_EQ(back.clip_fingerprint, ds.meta().clip_fingerprint);
}
