#include "funphase/data/cache.h"

#include <gtest/gtest.h>

#include <cstdlib>
#include <cstring>
#include <fstream>
#include <thread>

#include "data/data_test_util.h"
#include "funphase/core/atomic_file.h"
#include "funphase/core/error.h"

using namespace funphase;
using namespace funphase::testing;
namespace fs = std::filesystem;

namespace {

void expect_same_clips(const std::vector<data::Clip>& a, const std::vector<data::Clip>& b) {
  ASSERT_EQ(a.size(), b.size());
  for (size_t i = 0; i < a.size(); ++i) {
    SCOPED_TRACE(a[i].name);
    EXPECT_EQ(a[i].name, b[i].name);
    EXPECT_EQ(a[i].source, b[i].source);
    EXPECT_EQ(a[i].fps, b[i].fps);
    EXPECT_EQ(a[i].labels, b[i].labels);
    EXPECT_EQ(a[i].predefined_split, b[i].predefined_split);
    EXPECT_EQ(a[i].skeleton.names, b[i].skeleton.names);
    EXPECT_EQ(a[i].skeleton.parents, b[i].skeleton.parents);
    EXPECT_EQ(a[i].skeleton.offsets, b[i].skeleton.offsets);
    EXPECT_EQ(a[i].skeleton.euler_orders, b[i].skeleton.euler_orders);
    EXPECT_EQ(a[i].skeleton.end_sites, b[i].skeleton.end_sites);
    EXPECT_TRUE(torch::equal(a[i].rotations, b[i].rotations));
    EXPECT_TRUE(torch::equal(a[i].root_positions, b[i].root_positions));
  }
}

// A temporary dog folder of three small files plus the PAN lists, and a cache dir.
struct Fixture {
  fs::path root = temp_dir("cache_fixture");
  fs::path data = root / "dog";
  fs::path cache = root / "cache";
  Fixture() {
    fs::create_directories(data / "bvh");
    for (const char* stem : {"D1_010_KAN01_002", "D1_010_KAN01_003", "D1_010_KAN01_001"})
      fs::copy_file(dog_file(stem), data / "bvh" / (std::string(stem) + ".bvh"));
    for (const char* list : {"pan_split_train.txt", "pan_split_test.txt"})
      fs::copy_file(shared_data() / "mann_dog" / list, data / list);
  }
  ~Fixture() { fs::remove_all(root); }
  data::CachedClips load(std::vector<std::string>* warnings = nullptr) {
    data::CacheOptions o;
    o.dir = cache;
    o.warnings = warnings != nullptr;
    if (warnings) o.warn = [warnings](const std::string& w) { warnings->push_back(w); };
    return data::load_clips_cached(data, {}, o);
  }
};

// Moves a file's modification time forward without changing its content.
void touch(const fs::path& file) { fs::last_write_time(file, fs::last_write_time(file) + std::chrono::seconds(5)); }

}  // namespace

TEST(ClipCodec, EncodeDecodeIsExact) {
  std::vector<data::Clip> clips{walking_clip("a", 7, 4, 0.2, 1.0), walking_clip("b", 3, 5, -0.4, 2.0)};
  clips[0].labels = {{"style", "x"}, {"content", "y"}};
  clips[1].predefined_split = "test";
  clips[1].skeleton.end_sites[4] = {{1, 2, 3}};
  expect_same_clips(data::decode_clips(data::encode_clips(clips)), clips);
  std::string bytes = data::encode_clips(clips);
  EXPECT_THROW(data::decode_clips(bytes.substr(0, bytes.size() - 3)), Error);
  EXPECT_THROW(data::decode_clips(bytes + "x"), Error);
}

TEST(ClipCodec, AHugeValueAtAnyPlaceIsAnErrorNotAnAllocation) {
  // What a checksum cannot catch (a payload written corrupt, or forged): a
  // count or length anywhere claiming far more than the payload holds.
  // Every 8-byte slot in turn is set to 2^62; decoding must either succeed
  // (the slot held a value, not a count) or throw funphase::Error, never
  // allocate for the claim (std::bad_alloc) or read past the end.
  const std::string bytes = data::encode_clips({walking_clip("a", 5, 3, 0.2, 1.0), walking_clip("b", 4, 3, 0.1, 1.0)});
  int refused = 0;
  for (size_t at = 0; at + 8 <= bytes.size(); at += 8) {
    std::string bad = bytes;
    const uint64_t huge = uint64_t{1} << 62;
    std::memcpy(bad.data() + at, &huge, sizeof huge);
    try {
      (void)data::decode_clips(bad);
    } catch (const Error&) {
      ++refused;
    } catch (const std::exception& e) {
      ADD_FAILURE() << "byte " << at << ": " << e.what();
    }
  }
  EXPECT_GT(refused, 0);
}

TEST(ClipCache, SecondLoadComesFromTheCacheAndEqualsAFreshParse) {
  Fixture f;
  auto first = f.load();
  EXPECT_FALSE(first.from_cache);
  EXPECT_EQ(first.rebuild_reason, "no cache");
  ASSERT_TRUE(fs::exists(first.cache_file));
  EXPECT_EQ(first.cache_file.parent_path(), f.cache);
  auto second = f.load();
  EXPECT_TRUE(second.from_cache);
  expect_same_clips(second.clips, data::load_clips(f.data));
  EXPECT_EQ(second.clips[0].predefined_split, "test");  // D1_010_KAN01_001 sorts first
  EXPECT_EQ(second.clips[1].predefined_split, "train");
  // Other load options, other cache file.
  data::LoadOptions generic;
  generic.format = data::DatasetFormat::Generic;
  EXPECT_NE(data::cache_file_for(f.data, generic, f.cache), first.cache_file);
}

TEST(ClipCache, ASymlinkLoopOrALinkedCopyInTheFolderIsStampedOnce) {
  // The cache stamps the folder with the loader's own walk: a link back up
  // and a linked copy of a file neither fail the load nor add a clip.
  Fixture f;
  fs::create_directory_symlink(f.data, f.data / "bvh" / "loop");
  fs::create_symlink(f.data / "bvh" / "D1_010_KAN01_002.bvh", f.data / "copy.bvh");
  auto first = f.load();
  EXPECT_FALSE(first.from_cache);
  EXPECT_EQ(first.clips.size(), 3u);
  auto second = f.load();
  EXPECT_TRUE(second.from_cache);
  expect_same_clips(second.clips, data::load_clips(f.data));
}

TEST(ClipCache, TouchedModifiedAddedOrRemovedFilesRebuild) {
  Fixture f;
  f.load();
  touch(f.data / "bvh" / "D1_010_KAN01_003.bvh");
  auto touched = f.load();
  EXPECT_FALSE(touched.from_cache);
  EXPECT_NE(touched.rebuild_reason.find("D1_010_KAN01_003.bvh changed"), std::string::npos) << touched.rebuild_reason;
  EXPECT_TRUE(f.load().from_cache);

  // Content change: the last frame's first value, same file size not required.
  {
    std::ofstream out(f.data / "bvh" / "D1_010_KAN01_002.bvh", std::ios::app | std::ios::binary);
    out << "\r\n";
  }
  auto modified = f.load();
  EXPECT_FALSE(modified.from_cache);
  EXPECT_TRUE(f.load().from_cache);

  // A label list counts too.
  touch(f.data / "pan_split_test.txt");
  EXPECT_FALSE(f.load().from_cache);

  fs::copy_file(dog_file("D1_010_KAN01_004"), f.data / "bvh" / "D1_010_KAN01_004.bvh");
  auto added = f.load();
  EXPECT_FALSE(added.from_cache);
  EXPECT_NE(added.rebuild_reason.find("added"), std::string::npos);
  EXPECT_EQ(added.clips.size(), 4u);

  fs::remove(f.data / "bvh" / "D1_010_KAN01_003.bvh");
  auto removed = f.load();
  EXPECT_FALSE(removed.from_cache);
  EXPECT_NE(removed.rebuild_reason.find("removed"), std::string::npos);
  EXPECT_EQ(removed.clips.size(), 3u);
  EXPECT_TRUE(f.load().from_cache);
}

TEST(ClipCache, CorruptBytesAreRejectedAndRebuilt) {
  Fixture f;
  auto first = f.load();
  std::string bytes = read_file(first.cache_file);
  bytes[bytes.size() / 2] ^= 0x5a;
  write_text_atomically(first.cache_file, bytes);
  std::vector<std::string> warnings;
  ::testing::internal::CaptureStderr();
  auto corrupt = f.load(&warnings);
  EXPECT_EQ(::testing::internal::GetCapturedStderr(), "") << "the warning went to stderr, not to the callback";
  ASSERT_EQ(warnings.size(), 1u);
  EXPECT_EQ(warnings[0].rfind("rejected cache " + corrupt.cache_file.string(), 0), 0u) << warnings[0];
  EXPECT_FALSE(corrupt.from_cache);
  EXPECT_NE(corrupt.rebuild_reason.find("checksum"), std::string::npos) << corrupt.rebuild_reason;
  expect_same_clips(corrupt.clips, first.clips);
  auto again = f.load();
  EXPECT_TRUE(again.from_cache);
  expect_same_clips(again.clips, first.clips);

  // The magic string itself.
  bytes = read_file(first.cache_file);
  bytes[0] = 'X';
  write_text_atomically(first.cache_file, bytes);
  EXPECT_FALSE(f.load().from_cache);
  EXPECT_TRUE(f.load().from_cache);
}

TEST(ClipCache, TruncatedCacheIsRejectedAndRebuilt) {
  Fixture f;
  auto first = f.load();
  std::string bytes = read_file(first.cache_file);
  for (size_t keep : {bytes.size() - 1, bytes.size() / 3, size_t{10}, size_t{0}}) {
    write_text_atomically(first.cache_file, bytes.substr(0, keep));
    auto truncated = f.load();
    EXPECT_FALSE(truncated.from_cache) << keep;
    EXPECT_NE(truncated.rebuild_reason.find("truncated"), std::string::npos) << truncated.rebuild_reason;
    EXPECT_TRUE(f.load().from_cache);
  }
}

TEST(ClipCache, WarnsOnStderrNamingTheCache) {
  Fixture f;
  auto first = f.load();
  write_text_atomically(first.cache_file, "FPCLIPS\n garbage");
  data::CacheOptions o;
  o.dir = f.cache;
  ::testing::internal::CaptureStderr();
  auto rebuilt = data::load_clips_cached(f.data, {}, o);
  std::string err = ::testing::internal::GetCapturedStderr();
  EXPECT_FALSE(rebuilt.from_cache);
  EXPECT_NE(err.find("warning"), std::string::npos) << err;
  EXPECT_NE(err.find(first.cache_file.string()), std::string::npos) << err;
}

TEST(ClipCache, UnwritableCacheDirOnlyWarns) {
  Fixture f;
  write_text_atomically(f.root / "blocker", "a file where the cache folder should be");
  data::CacheOptions o;
  o.dir = f.root / "blocker" / "cache";
  o.warnings = false;
  auto result = data::load_clips_cached(f.data, {}, o);
  EXPECT_EQ(result.clips.size(), 3u);
  EXPECT_FALSE(result.from_cache);
}

TEST(ClipCache, DefaultDirectoryFollowsTheEnvironment) {
  auto saved = [](const char* name) -> std::optional<std::string> {
    const char* v = std::getenv(name);
    return v ? std::optional<std::string>(v) : std::nullopt;
  };
  auto own = saved("FUNPHASE_CACHE_DIR"), xdg = saved("XDG_CACHE_HOME"), home = saved("HOME");
  ::setenv("FUNPHASE_CACHE_DIR", "/tmp/fp-own", 1);
  ::setenv("XDG_CACHE_HOME", "/tmp/fp-xdg", 1);
  EXPECT_EQ(data::default_cache_dir(), fs::path("/tmp/fp-own"));
  ::unsetenv("FUNPHASE_CACHE_DIR");
  EXPECT_EQ(data::default_cache_dir(), fs::path("/tmp/fp-xdg/funphase"));
  ::unsetenv("XDG_CACHE_HOME");
  ::setenv("HOME", "/tmp/fp-home", 1);
  EXPECT_EQ(data::default_cache_dir(), fs::path("/tmp/fp-home/.cache/funphase"));
  auto restore = [](const char* name, const std::optional<std::string>& v) {
    if (v) ::setenv(name, v->c_str(), 1);
    else ::unsetenv(name);
  };
  restore("FUNPHASE_CACHE_DIR", own);
  restore("XDG_CACHE_HOME", xdg);
  restore("HOME", home);
}

TEST(ClipCache, SyntheticIsNeverCached) {
  auto dir = temp_dir("cache_synthetic");
  data::CacheOptions o;
  o.dir = dir;
  auto result = data::load_clips_cached("synthetic", {}, o);
  EXPECT_FALSE(result.clips.empty());
  EXPECT_TRUE(result.cache_file.empty());
  EXPECT_TRUE(fs::is_empty(dir));
  fs::remove_all(dir);
}
