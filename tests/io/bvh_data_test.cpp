// Every BVH file of the shared motion data parses and survives a round trip
// (read -> format -> parse) to 1e-4 with the same structure and frame time.
#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <iostream>

#include "bvh_test_util.h"
#include "funphase/core/atomic_file.h"
#include "funphase/io/bvh.h"
#include "support/test_paths.h"

namespace fs = std::filesystem;
using namespace funphase;
using namespace funphase::io;

namespace {
std::vector<fs::path> shared_bvh_files() {
  std::vector<fs::path> files;
  for (const auto& entry : fs::recursive_directory_iterator(funphase::testing::shared_data())) {
    std::string ext = entry.path().extension().string();
    std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return std::tolower(c); });
    if (entry.is_regular_file() && ext == ".bvh") files.push_back(entry.path());
  }
  std::sort(files.begin(), files.end());
  return files;
}
}  // namespace

TEST(BvhSharedData, EveryFileParsesAndRoundTrips) {
  if (!fs::is_directory(funphase::testing::shared_data())) {
    GTEST_SKIP() << "shared data folder " << funphase::testing::shared_data() << " does not exist";
  }
  const std::vector<fs::path> files = shared_bvh_files();
  EXPECT_GE(files.size(), 300u) << "expected the ~387 shared BVH files";
  int64_t frames = 0, bytes_in = 0, bytes_out = 0;
  for (const fs::path& path : files) {
    SCOPED_TRACE(path.string());
    const std::string text = read_file(path);
    Bvh original;
    ASSERT_NO_THROW(original = parse_bvh(text, path.string()));
    EXPECT_GT(original.num_frames, 0);
    EXPECT_GT(original.num_channels(), 0);
    ASSERT_EQ(original.values.size(), static_cast<size_t>(original.num_frames * original.num_channels()));
    const std::string formatted = format_bvh(original);
    // Written files stay about as small as the originals (no 17-digit noise).
    EXPECT_LE(formatted.size(), text.size() * 21 / 20);
    Bvh again = parse_bvh(formatted, path.string() + " (formatted)");
    funphase::testing::expect_same_bvh(original, again, 1e-4);
    frames += original.num_frames;
    bytes_in += static_cast<int64_t>(text.size());
    bytes_out += static_cast<int64_t>(formatted.size());
    if (::testing::Test::HasFailure()) break;  // one broken file is enough to read
  }
  EXPECT_GT(frames, 100000);
  std::cout << files.size() << " files, " << frames << " frames, " << bytes_in << " bytes read, " << bytes_out
            << " bytes written\n";
}

TEST(BvhSharedData, KnownFilesHaveTheDocumentedLayout) {
  const fs::path root = funphase::testing::shared_data();
  if (!fs::is_directory(root)) GTEST_SKIP() << "shared data folder " << root << " does not exist";
  Bvh namco = read_bvh(root / "bandai_namco/dataset-2/data/dataset-2_run_normal_003.bvh");
  EXPECT_EQ(namco.joints.size(), 22u);
  for (const BvhJoint& joint : namco.joints) EXPECT_EQ(joint.channels.size(), 6u) << joint.name;
  EXPECT_EQ(namco.num_frames, 75);
  EXPECT_EQ(namco.frame_time, 0.0333333);
  EXPECT_EQ(namco.joints[1].name, "Hips");
  EXPECT_EQ(namco.joints[1].offset, (motion::Vec3{-0.726466, 93.3139, -2.00062}));
  EXPECT_EQ(namco.value(0, 8), -427.272);  // Hips Zposition, first frame

  Bvh dog = read_bvh(root / "mann_dog/bvh/D1_047z_KAN01_004.bvh");  // CRLF
  EXPECT_EQ(dog.joints.size(), 21u);
  EXPECT_EQ(dog.num_frames, 1054);
  EXPECT_EQ(dog.value(0, 0), -14.9401);
  int64_t end_sites = 0;
  for (const BvhJoint& joint : dog.joints) end_sites += static_cast<int64_t>(joint.end_sites.size());
  EXPECT_EQ(end_sites, 6);

  Bvh style = read_bvh(root / "100style_sample/bvh/angry_reference.bvh");
  EXPECT_EQ(style.joints.size(), 23u);
  EXPECT_EQ(style.num_frames, 4942);
  EXPECT_EQ(style.skeleton().euler_orders[0], "YXZ");
}
