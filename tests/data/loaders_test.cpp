#include "funphase/data/loaders.h"

#include <gtest/gtest.h>

#include <fstream>

#include "data/data_test_util.h"
#include "funphase/core/atomic_file.h"
#include "funphase/core/error.h"
#include "funphase/data/synthetic.h"

using namespace funphase;
using namespace funphase::testing;
namespace fs = std::filesystem;

namespace {

void copy_into(const fs::path& file, const fs::path& dir, const std::string& new_name = "") {
  fs::create_directories(dir);
  fs::copy_file(file, dir / (new_name.empty() ? file.filename().string() : new_name),
                fs::copy_options::overwrite_existing);
}

template <typename F>
std::string error_of(F&& f) {
  try {
    f();
  } catch (const Error& e) {
    return e.what();
  }
  ADD_FAILURE() << "expected a funphase::Error";
  return "";
}

}  // namespace

TEST(Formats, NamesRoundTripAndUnknownIsRejected) {
  for (auto f : {data::DatasetFormat::Auto, data::DatasetFormat::BandaiNamco, data::DatasetFormat::Style100,
                 data::DatasetFormat::MannDog, data::DatasetFormat::Generic, data::DatasetFormat::Synthetic})
    EXPECT_EQ(data::parse_format(data::format_name(f)), f);
  EXPECT_EQ(data::parse_format("mann_dog"), data::DatasetFormat::MannDog);
  EXPECT_NE(error_of([] { data::parse_format("lafan"); }).find("lafan"), std::string::npos);
}

TEST(Formats, DetectedFromTheFilesAround) {
  EXPECT_EQ(data::detect_format(bandai1_file()), data::DatasetFormat::BandaiNamco);
  EXPECT_EQ(data::detect_format(bandai2_file()), data::DatasetFormat::BandaiNamco);
  EXPECT_EQ(data::detect_format(dog_file()), data::DatasetFormat::MannDog);
  EXPECT_EQ(data::detect_format(style100_file()), data::DatasetFormat::Style100);
  EXPECT_EQ(data::detect_format("synthetic"), data::DatasetFormat::Synthetic);
  auto dir = temp_dir("detect_generic");
  copy_into(dog_file(), dir / "a" / "b" / "c");
  EXPECT_EQ(data::detect_format(dir / "a" / "b" / "c" / dog_file().filename()), data::DatasetFormat::Generic);
  fs::remove_all(dir);
}

TEST(ListBvhFiles, MissingEmptyAndSorted) {
  EXPECT_NE(error_of([] { data::list_bvh_files("/nonexistent/funphase/dir"); }).find("/nonexistent/funphase/dir"),
            std::string::npos);
  auto dir = temp_dir("list_bvh");
  EXPECT_THROW(data::list_bvh_files(dir), Error);
  for (const char* name : {"b/z.bvh", "a.BVH", "b/a.bvh", "c.txt"}) write_text_atomically(dir / name, "x");
  auto files = data::list_bvh_files(dir);
  ASSERT_EQ(files.size(), 3u);
  EXPECT_EQ(files[0].filename(), "a.BVH");
  EXPECT_EQ(files[1].lexically_relative(dir).generic_string(), "b/a.bvh");
  EXPECT_EQ(files[2].lexically_relative(dir).generic_string(), "b/z.bvh");
  fs::remove_all(dir);
}

TEST(ListBvhFiles, SymlinkLoopsAndLinkedCopiesCountOnce) {
  auto dir = temp_dir("list_bvh_links");
  write_text_atomically(dir / "real" / "walk.bvh", "x");
  fs::create_directory_symlink(dir, dir / "real" / "loop");        // a loop back to the top
  fs::create_directory_symlink(dir / "real", dir / "again");       // the same folder twice
  fs::create_symlink(dir / "real" / "walk.bvh", dir / "copy.bvh");  // a linked copy of a file
  const auto files = data::list_bvh_files(dir);
  ASSERT_EQ(files.size(), 1u);
  EXPECT_EQ(fs::canonical(files[0]), fs::canonical(dir / "real" / "walk.bvh"));
  fs::remove_all(dir);
}

TEST(LoadClips, BandaiNamcoLabelsFromJsonAndEachSubsetsCfg) {
  auto clip = data::load_clips(bandai1_file("dataset-1_bow_active_001")).at(0);
  EXPECT_EQ(clip.labels.at("content"), "bow");
  EXPECT_EQ(clip.labels.at("style"), "active");
  EXPECT_EQ(clip.name, "dataset-1_bow_active_001");
  EXPECT_EQ(clip.num_joints(), 21);  // joint_Root folded into Hips
  EXPECT_EQ(clip.skeleton.names[0], "Hips");
  EXPECT_DOUBLE_EQ(clip.fps, 30.0);
  // dataset-2's indices mean other things: content 0 walk, style 4 masculine.
  auto clip2 = data::load_clips(bandai2_file()).at(0);
  EXPECT_EQ(clip2.labels.at("content"), "walk");
  EXPECT_EQ(clip2.labels.at("style"), "masculine");
}

TEST(LoadClips, BandaiNamcoBadOrMissingJsonNamesTheFile) {
  auto dir = temp_dir("bandai_bad");
  fs::create_directories(dir / "cfg");
  for (const char* cfg : {"content_label.txt", "style_label.txt"})
    fs::copy_file(shared_data() / "bandai_namco" / "dataset-1" / "cfg" / cfg, dir / "cfg" / cfg);
  copy_into(bandai1_file(), dir / "data");
  EXPECT_NE(error_of([&] { data::load_clips(dir / "data"); }).find("dataset-1_walk_normal_002"), std::string::npos);
  write_text_atomically(dir / "data" / "dataset-1_walk_normal_002.json", "{\"content\": 99, \"style\": 0}");
  std::string message = error_of([&] { data::load_clips(dir / "data"); });
  EXPECT_NE(message.find("dataset-1_walk_normal_002.json"), std::string::npos) << message;
  EXPECT_NE(message.find("99"), std::string::npos) << message;
  write_text_atomically(dir / "data" / "dataset-1_walk_normal_002.json", "{\"content\": ");
  EXPECT_NE(error_of([&] { data::load_clips(dir / "data"); }).find(".json"), std::string::npos);
  write_text_atomically(dir / "data" / "dataset-1_walk_normal_002.json", "{\"content\": 2, \"style\": 3}");
  auto clip = data::load_clips(dir / "data").at(0);
  EXPECT_EQ(clip.labels.at("content"), "dash");
  EXPECT_EQ(clip.labels.at("style"), "angry");
  fs::remove_all(dir);
}

TEST(LoadClips, Style100StyleFromTheFileName) {
  auto clip = data::load_clips(style100_file()).at(0);
  EXPECT_EQ(clip.labels.at("style"), "Rushed");
  EXPECT_EQ(clip.num_joints(), 23);
  EXPECT_DOUBLE_EQ(clip.fps, 60.0);
  // Forced format without style_names.txt: the name as written.
  auto dir = temp_dir("style100_forced");
  copy_into(style100_file(), dir, "Purple_FW.bvh");
  data::LoadOptions o;
  o.format = data::DatasetFormat::Style100;
  EXPECT_EQ(data::load_clips(dir, o).at(0).labels.at("style"), "Purple");
  // With the list present, an unknown style is an error naming the file.
  fs::copy_file(shared_data() / "100style_sample" / "style_names.txt", dir / "style_names.txt");
  EXPECT_NE(error_of([&] { data::load_clips(dir); }).find("Purple_FW.bvh"), std::string::npos);
  fs::remove_all(dir);
}

TEST(LoadClips, MannDogHasNoLabelsAndThePanSplit) {
  auto train = data::load_clips(dog_file()).at(0);
  EXPECT_TRUE(train.labels.empty());
  EXPECT_EQ(train.predefined_split, "train");
  EXPECT_EQ(train.num_joints(), 21);
  auto test = data::load_clips(dog_file("D1_010_KAN01_001")).at(0);
  EXPECT_EQ(test.predefined_split, "test");
  // The format override ignores the lists.
  data::LoadOptions o;
  o.format = data::DatasetFormat::Generic;
  EXPECT_EQ(data::load_clips(dog_file(), o).at(0).predefined_split, "");
}

TEST(LoadClips, GenericLabelFromPattern) {
  auto dir = temp_dir("generic_labels");
  copy_into(dog_file(), dir / "happy", "style=happy_001.bvh");
  copy_into(dog_file(), dir / "other", "nostyle.bvh");
  data::LoadOptions o;
  o.format = data::DatasetFormat::Generic;
  o.label_pattern = "style=([a-z]+)_";
  o.label_kind = "style";
  auto clips = data::load_clips(dir, o);
  ASSERT_EQ(clips.size(), 2u);
  EXPECT_EQ(clips[0].name, "style=happy_001");
  EXPECT_EQ(clips[0].labels.at("style"), "happy");
  EXPECT_TRUE(clips[1].labels.empty());
  // On the relative path, folders included.
  o.label_pattern = "^([a-z]+)/";
  clips = data::load_clips(dir, o);
  EXPECT_EQ(clips[0].labels.at("style"), "happy");
  EXPECT_EQ(clips[1].labels.at("style"), "other");
  o.label_pattern = "style=[a-z]+";
  EXPECT_NE(error_of([&] { data::load_clips(dir, o); }).find("capture group"), std::string::npos);
  o.label_pattern = "([a-z";
  EXPECT_THROW(data::load_clips(dir, o), Error);
  fs::remove_all(dir);
}

TEST(LoadClips, CollidingStemsUseRelativePaths) {
  auto dir = temp_dir("stems");
  copy_into(dog_file(), dir / "x", "walk.bvh");
  copy_into(dog_file(), dir / "y", "walk.bvh");
  auto clips = data::load_clips(dir);
  ASSERT_EQ(clips.size(), 2u);
  EXPECT_EQ(clips[0].name, "x/walk");
  EXPECT_EQ(clips[1].name, "y/walk");
  fs::remove_all(dir);
}

TEST(LoadClips, TruncatedFileIsAnErrorNamingIt) {
  auto dir = temp_dir("truncated");
  std::string text = read_file(dog_file());
  write_text_atomically(dir / "cut.bvh", text.substr(0, text.size() / 2 - 7));
  std::string message = error_of([&] { data::load_clips(dir); });
  EXPECT_NE(message.find("cut.bvh"), std::string::npos) << message;
  fs::remove_all(dir);
}

TEST(LoadClips, SyntheticIsTheEmbeddedSet) {
  auto clips = data::load_clips("synthetic");
  EXPECT_EQ(clips.size(), data::synthetic_dataset().size());
  ASSERT_FALSE(clips.empty());
  EXPECT_TRUE(clips[0].labels.count("style"));
  data::LoadOptions o;
  o.format = data::DatasetFormat::Synthetic;
  EXPECT_THROW(data::load_clips("/tmp", o), Error);
}
