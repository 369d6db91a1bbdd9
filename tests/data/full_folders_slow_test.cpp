// Whole-folder loads of every dataset (tens of seconds): data_slow_test, label slow.
#include <gtest/gtest.h>

#include "data/data_test_util.h"
#include "funphase/data/batch.h"
#include "funphase/data/cache.h"
#include "funphase/data/dataset.h"
#include "funphase/data/loaders.h"

using namespace funphase;
using namespace funphase::testing;
namespace fs = std::filesystem;

TEST(FullFolders, BandaiNamcoEveryClipLabelledOnOneTopology) {
  auto clips = data::load_clips(shared_data() / "bandai_namco");
  EXPECT_EQ(clips.size(), 174u + 168u);
  for (const auto& c : clips) {
    ASSERT_TRUE(c.labels.count("content") && c.labels.count("style")) << c.name;
    EXPECT_TRUE(c.skeleton.same_topology(clips[0].skeleton)) << c.name;
    EXPECT_EQ(c.num_joints(), 21);
    EXPECT_EQ(c.fps, 30.0);
  }
  data::MotionDataset ds(std::move(clips), {});
  EXPECT_EQ(ds.stats().topologies.size(), 1u);
  EXPECT_EQ(ds.label_values().at("style").size(), 15u + 7u - 3u);  // active, feminine and normal are in both subsets
}

TEST(FullFolders, MannDogPanSplitAndCachedLoadEqualsParse) {
  auto dir = temp_dir("slow_dog_cache");
  data::CacheOptions cache;
  cache.dir = dir;
  cache.warnings = false;
  auto parsed = data::load_clips_cached(shared_data() / "mann_dog", {}, cache);
  auto cached = data::load_clips_cached(shared_data() / "mann_dog", {}, cache);
  ASSERT_TRUE(cached.from_cache);
  ASSERT_EQ(parsed.clips.size(), 42u);
  for (size_t i = 0; i < parsed.clips.size(); ++i) {
    EXPECT_EQ(parsed.clips[i].name, cached.clips[i].name);
    EXPECT_TRUE(torch::equal(parsed.clips[i].rotations, cached.clips[i].rotations));
    EXPECT_TRUE(torch::equal(parsed.clips[i].root_positions, cached.clips[i].root_positions));
  }
  data::DatasetOptions o;
  o.fps = 30;
  data::MotionDataset ds(std::move(cached.clips), o);
  int tests = 0, vals = 0;
  for (size_t c = 0; c < ds.clips().size(); ++c) {
    if (ds.split_of(c) == data::Split::Test) {
      ++tests;
      EXPECT_EQ(ds.clips()[c].predefined_split, "test");
    }
    vals += ds.split_of(c) == data::Split::Val;
  }
  EXPECT_EQ(tests, 12);
  EXPECT_EQ(vals, 3);  // round(0.1 * 30)
  auto batch = data::make_batch(ds, {ds.windows(data::Split::Train).front(), ds.windows(data::Split::Test).back()},
                                torch::kCPU);
  EXPECT_EQ(batch.rot6d.sizes(), (std::vector<int64_t>{2, 60, 21, 6}));
  fs::remove_all(dir);
}

TEST(FullFolders, Style100AllThree) {
  auto clips = data::load_clips(shared_data() / "100style_sample");
  ASSERT_EQ(clips.size(), 3u);
  EXPECT_EQ(clips[0].labels.at("style"), "Angry");
  EXPECT_EQ(clips[1].labels.at("style"), "Elated");
  EXPECT_EQ(clips[2].labels.at("style"), "Rushed");
}

// Mirror images on every set (data/mirror.h): estimated from each set's own
// train clips, every joint of a mirrored window lands where its partner was,
// reflected (measured: 0.04 cm at worst on Bandai Namco, 0.15 on the dog),
// and the mirrored mean local rotations agree with the recorded ones
// (1 + 2 cos of the angle between them; measured 2.79 to 2.97: 2.5 is 41
// degrees). The chicken's rig leans its spine bone 0.351 cm off the midline,
// so its spine, neck, head and wings land about 2 x 0.351 cm off, measured
// as the worst (mirror_test.cpp).
TEST(FullFolders, EverySetMirrorsOntoItsPartners) {
  for (const char* folder : {"bandai_namco", "100style_sample", "mann_dog", "truebones_chicken"}) {
    SCOPED_TRACE(folder);
    data::DatasetOptions options;
    options.fps = 30;
    options.window_frames = 30;
    options.stride = 30;
    data::MotionDataset ds(data::load_clips(shared_data() / folder), options);
    const auto& map = ds.mirror_map(0);
    for (size_t j = 0; j < map.agreement.size(); ++j)
      EXPECT_GT(map.agreement[j], 2.5) << ds.skeletons()[0].names[j];
    EXPECT_LT(largest_mirror_miss_cm(ds), std::string(folder) == "truebones_chicken" ? 2 * 0.351 + 0.005 : 0.5);
  }
}
