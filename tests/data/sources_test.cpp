// Data sources: names, manifests, what run folders record, one dataset over
// several sources (each split on its own) and per-skeleton statistics.
#include "funphase/data/sources.h"

#include <algorithm>
#include <set>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <torch/torch.h>

#include "data/data_test_util.h"
#include "funphase/core/atomic_file.h"
#include "funphase/core/error.h"
#include "funphase/data/dataset.h"
#include "support/test_paths.h"

using namespace funphase;
using namespace funphase::testing;

namespace {

data::DataSource source(const std::string& path, const std::string& name = "", double weight = 1.0) {
  data::DataSource s;
  s.path = path;
  s.name = name;
  s.weight = weight;
  return s;
}

// `n` clips on test_skeleton(joints), each named "<prefix><i>" and set to
// skeleton name `name`.
std::vector<data::Clip> named_clips(const std::string& name, const std::string& prefix, int n, int64_t joints,
                                    double speed) {
  std::vector<data::Clip> out;
  for (int i = 0; i < n; ++i) {
    std::string clip_name = prefix;  // += rather than +: GCC 12's false stringop-overflow in C++20 (bug 105651)
    clip_name += std::to_string(i);
    auto c = walking_clip(clip_name, 24 + 2 * i, joints, 0.3 * i, speed);
    c.skeleton.name = name;
    out.push_back(std::move(c));
  }
  return out;
}

}  // namespace

TEST(DataSources, DefaultNamesAreTheFolderOrFileName) {
  EXPECT_EQ(data::default_source_name("../shared/data/bandai_namco/"), "bandai_namco");
  EXPECT_EQ(data::default_source_name("/data/mann_dog"), "mann_dog");
  EXPECT_EQ(data::default_source_name("clips/Walk.BVH"), "Walk");
  EXPECT_EQ(data::default_source_name("synthetic"), "synthetic");
  const auto named = data::resolve_sources({source("/data/mann_dog"), source("x/dog", "other")});
  EXPECT_EQ(named[0].name, "mann_dog");
  EXPECT_EQ(named[1].name, "other");
}

TEST(DataSources, ResolveRefusesCollidingNamesBadWeightsAndFormats) {
  const auto collide = error_message([] { data::resolve_sources({source("a/dog"), source("b/dog")}); });
  EXPECT_NE(collide.find("a/dog and b/dog are both named 'dog'"), std::string::npos) << collide;
  const auto weight = error_message([] { data::resolve_sources({source("a/dog", "", 0.0)}); });
  EXPECT_NE(weight.find("weight must be finite and > 0"), std::string::npos) << weight;
  auto bad = source("a/dog");
  bad.format = "fbx";
  EXPECT_THROW(data::resolve_sources({bad}), Error);
  EXPECT_THROW(data::resolve_sources({}), Error);
}

TEST(DataSources, ManifestPathsAreRelativeToItAndKeysAreStrict) {
  const auto dir = temp_dir("sources_manifest");
  const auto file = dir / "zoo.json";
  write_text_atomically(file, R"({"sources": [{"path": "dog", "weight": 2}, {"path": "synthetic", "name": "gaits"},
                                               {"path": "/abs/humans", "format": "bandai"}]})");
  const auto sources = data::sources_from_arguments({file.string(), "more"}, "generic", "(x)");
  ASSERT_EQ(sources.size(), 4u);
  EXPECT_EQ(sources[0].path, (dir / "dog").string());
  EXPECT_EQ(sources[0].weight, 2.0);
  EXPECT_EQ(sources[0].format, "auto");  // --format applies to plain --data arguments only
  EXPECT_EQ(sources[1].path, "synthetic");
  EXPECT_EQ(sources[1].name, "gaits");
  EXPECT_EQ(sources[2].path, "/abs/humans");
  EXPECT_EQ(sources[2].format, "bandai");
  EXPECT_EQ(sources[3].path, "more");
  EXPECT_EQ(sources[3].format, "generic");
  EXPECT_EQ(sources[3].label_pattern, "(x)");

  write_text_atomically(file, R"({"sources": [{"path": "dog", "wieght": 2}]})");
  EXPECT_EQ(error_message([&] { data::read_source_manifest(file); }),
            file.string() + ": manifest.sources[0].wieght: unknown key (a source has path, format, label_pattern, "
                            "name and weight)");
  write_text_atomically(file, R"({"sources": [{"path": "dog", "weight": "heavy"}]})");
  EXPECT_NE(error_message([&] { data::read_source_manifest(file); }).find("manifest.sources[0].weight: expected a number"),
            std::string::npos);
  write_text_atomically(file, R"({"sources": []})");
  EXPECT_NE(error_message([&] { data::read_source_manifest(file); }).find("non-empty list"), std::string::npos);
  std::filesystem::remove_all(dir);
}

TEST(DataSources, RunFoldersRecordEverySourceAndReadOldRunsAsOne) {
  const auto sources = data::resolve_sources({source("/data/mann_dog", "", 2.0), source("synthetic", "gaits")});
  const auto j = data::run_data_json(sources, nlohmann::json{{"fps", 30}});
  EXPECT_EQ(j.at("path"), "/data/mann_dog");  // what runs wrote before there were several
  const auto back = data::run_data_sources(j, "data");
  ASSERT_EQ(back.size(), 2u);
  EXPECT_EQ(back[0].name, "mann_dog");
  EXPECT_EQ(back[0].weight, 2.0);
  EXPECT_EQ(back[1].name, "gaits");
  const auto old = data::run_data_sources(nlohmann::json{{"path", "/data/bandai_namco/"}, {"format", "bandai"}}, "data");
  ASSERT_EQ(old.size(), 1u);
  EXPECT_EQ(old[0].name, "bandai_namco");
  EXPECT_EQ(old[0].format, "bandai");
  EXPECT_EQ(data::single_source(old, "run").path, "/data/bandai_namco/");
  EXPECT_NE(error_message([&] { data::single_source(back, "run"); }).find("trained on 2 sources"), std::string::npos);
}

TEST(DataSources, LoadingNamesEverySkeletonAndKeepsClipNamesUnique) {
  const auto loaded = data::load_sources(data::resolve_sources({source("synthetic", "a"), source("synthetic", "b")}),
                                         data::CacheOptions{});
  ASSERT_EQ(loaded.clips.size() % 2, 0u);
  const size_t half = loaded.clips.size() / 2;
  std::set<std::string> names;
  for (size_t i = 0; i < loaded.clips.size(); ++i) {
    const auto& c = loaded.clips[i];
    EXPECT_EQ(c.skeleton.name, i < half ? "a" : "b");
    EXPECT_EQ(c.name.substr(0, 2), i < half ? "a/" : "b/");  // the same stems in both: prefixed
    names.insert(c.name);
  }
  EXPECT_EQ(names.size(), loaded.clips.size());
}

TEST(DataSources, EachSourceIsSplitAsIfItWereAlone) {
  auto humans = named_clips("humans", "h", 10, 6, 2.0);
  auto birds = named_clips("birds", "b", 7, 4, 1.0);
  data::DatasetOptions o;
  o.val_fraction = 0.2;
  o.test_fraction = 0.2;
  o.seed = 5;
  std::vector<data::Clip> mixed;  // interleaved, so a split over all clips would differ
  for (size_t i = 0; i < 10; ++i) {
    mixed.push_back(humans[i]);
    if (i < birds.size()) mixed.push_back(birds[i]);
  }
  const auto alone_h = data::split_clips(humans, o), alone_b = data::split_clips(birds, o), both = data::split_clips(mixed, o);
  std::vector<data::Split> got_h, got_b;
  for (size_t i = 0; i < mixed.size(); ++i) (mixed[i].skeleton.name == "humans" ? got_h : got_b).push_back(both[i]);
  EXPECT_EQ(got_h, alone_h);
  EXPECT_EQ(got_b, alone_b);
  // Each source holds clips out: 2 test and 2 val of 10, 1 and 1 of 7.
  EXPECT_EQ(std::count(alone_h.begin(), alone_h.end(), data::Split::Test), 2);
  EXPECT_EQ(std::count(alone_b.begin(), alone_b.end(), data::Split::Test), 1);
}

TEST(DataSources, EachTopologyHasItsOwnRootStatisticsAndOldMetasReadThePooledOnes) {
  auto clips = named_clips("fast", "f", 3, 6, 3.0);
  for (auto& c : named_clips("slow", "s", 3, 4, 0.5)) clips.push_back(std::move(c));
  data::DatasetOptions o;
  o.window_frames = 8;
  o.stride = 4;
  o.val_fraction = 0;
  o.test_fraction = 0;
  const data::MotionDataset ds(clips, o);
  // By hand: every canonical root frame of one topology's train windows.
  for (int64_t joints : {6, 4}) {
    torch::Tensor all;
    for (const auto& ref : ds.windows(data::Split::Train)) {
      if (ds.clips()[ref.clip].num_joints() != joints) continue;
      auto root = ds.window(ref).root.to(torch::kFloat64);
      all = all.defined() ? torch::cat({all, root}) : root;
    }
    const auto r = ds.stats().root_of(test_skeleton(joints));
    for (int a = 0; a < 3; ++a) {
      EXPECT_NEAR(r.mean[a], all.select(1, a).mean().item<double>(), 1e-6);
      EXPECT_NEAR(r.std[a], std::max(all.select(1, a).std(false).item<double>(), 1e-3), 1e-6);
    }
  }
  EXPECT_GT(ds.stats().root_of(test_skeleton(6)).std[2], 3 * ds.stats().root_of(test_skeleton(4)).std[2]);
  // A skeleton the statistics never saw reads the pooled normalisation.
  const auto unseen = ds.stats().root_of(test_skeleton(5));
  EXPECT_EQ(unseen.mean, ds.stats().root_mean);
  EXPECT_EQ(unseen.std, ds.stats().root_std);

  const auto dir = temp_dir("sources_meta");
  data::save_dataset_meta(dir, ds.meta());
  const auto back = data::load_dataset_meta(dir);
  EXPECT_EQ(back.stats.root_of(test_skeleton(4)).mean, ds.stats().root_of(test_skeleton(4)).mean);
  // A meta written before per-topology statistics: each topology reads the pooled ones.
  auto j = nlohmann::json::parse(read_file(dir / "dataset_meta.json"));
  for (auto& t : j["stats"]["topologies"]) {
    t.erase("root_mean");
    t.erase("root_std");
  }
  write_text_atomically(dir / "dataset_meta.json", j.dump());
  EXPECT_EQ(data::load_dataset_meta(dir).stats.root_of(test_skeleton(4)).std, ds.stats().root_std);
  // Such a run on two topologies trained with the pooled normalisation: it is not resumed with another.
  EXPECT_NE(error_message([&] { data::check_same_dataset(dir, ds.meta(), "data"); })
                .find("before root statistics were kept per topology"),
            std::string::npos);
  data::save_dataset_meta(dir, ds.meta());
  EXPECT_NO_THROW(data::check_same_dataset(dir, ds.meta(), "data"));
  std::filesystem::remove_all(dir);
}

TEST(DataSources, LaterCommandsReadTheSourceTheirDataNames) {
  auto dog = source("/data/mann_dog");
  dog.format = "dog";
  auto humans = source("/data/bandai_namco");
  humans.format = "bandai";
  humans.label_pattern = "(x)";
  const auto two = data::resolve_sources({dog, humans});
  // The folder named, with its own settings (however the path is spelled).
  EXPECT_EQ(data::source_for(two, "/data/bandai_namco/", "run").format, "bandai");
  EXPECT_EQ(data::source_for(two, "/data/bandai_namco/", "run").label_pattern, "(x)");
  // Another folder: auto with several sources, the only source's settings with one.
  EXPECT_EQ(data::source_for(two, "/elsewhere", "run").format, "auto");
  const auto one = data::source_for(data::resolve_sources({dog}), "/elsewhere", "run");
  EXPECT_EQ(one.path, "/elsewhere");
  EXPECT_EQ(one.format, "dog");
  // No --data: the run's only source, or a request for one.
  EXPECT_EQ(data::source_for(data::resolve_sources({dog}), "", "run").path, "/data/mann_dog");
  EXPECT_NE(error_message([&] { data::source_for(two, "", "run"); }).find("pass --data"), std::string::npos);
  EXPECT_EQ(data::normal_data_path("synthetic"), "synthetic");
  EXPECT_EQ(data::normal_data_path("/a/b/../c/"), "/a/c");
}
