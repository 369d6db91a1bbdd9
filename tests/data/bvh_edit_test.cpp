// Cutting and resampling BVH files as files: the hierarchy is the input's, the
// values on original frame times are the input's, and the frames between them
// are SLERPed rotations in each joint's own Euler order.
#include "funphase/data/bvh_edit.h"

#include <gtest/gtest.h>

#include <cmath>

#include "data/data_test_util.h"
#include "funphase/core/error.h"
#include "funphase/data/resample.h"
#include "funphase/motion/rotation.h"
#include "support/test_support.h"

using namespace funphase;
using namespace funphase::testing;

namespace {

// Expects `expr` to throw a funphase::Error whose message contains `text`.
#define EXPECT_THAT_ERROR(expr, text)                                  \
  EXPECT_NE(error_message([&] { (void)(expr); }).find(text), std::string::npos) \
      << "message: " << error_message([&] { (void)(expr); })

void expect_same_hierarchy(const io::Bvh& a, const io::Bvh& b) {
  ASSERT_EQ(a.joints.size(), b.joints.size());
  for (size_t j = 0; j < a.joints.size(); ++j) {
    SCOPED_TRACE(a.joints[j].name);
    EXPECT_EQ(a.joints[j].name, b.joints[j].name);
    EXPECT_EQ(a.joints[j].parent, b.joints[j].parent);
    EXPECT_EQ(a.joints[j].offset, b.joints[j].offset);
    EXPECT_EQ(a.joints[j].channels, b.joints[j].channels);
    EXPECT_EQ(a.joints[j].end_sites, b.joints[j].end_sites);
  }
}

// One ROOT with 6 channels (positions, then ZXY) and a child with YXZ, its
// angles given per frame.
io::Bvh two_joint_bvh(const std::vector<std::array<double, 9>>& frames, double frame_time) {
  io::Bvh bvh;
  using C = io::Channel;
  bvh.joints.push_back({"Hips", -1, {0, 90, 0},
                        {C::Xposition, C::Yposition, C::Zposition, C::Zrotation, C::Xrotation, C::Yrotation}, {}});
  bvh.joints.push_back({"Head", 0, {0, 20, 0}, {C::Yrotation, C::Xrotation, C::Zrotation}, {{0, 5, 0}}});
  bvh.frame_time = frame_time;
  bvh.num_frames = static_cast<int64_t>(frames.size());
  for (const auto& f : frames) bvh.values.insert(bvh.values.end(), f.begin(), f.end());
  return bvh;
}

}  // namespace

TEST(BvhEdit, CutKeepsTheRowsAndTheHierarchy) {
  io::Bvh bvh = two_joint_bvh({{1, 2, 3, 4, 5, 6, 7, 8, 9}, {10, 11, 12, 13, 14, 15, 16, 17, 18},
                               {19, 20, 21, 22, 23, 24, 25, 26, 27}},
                              1.0 / 30);
  io::Bvh cut = data::cut_bvh(bvh, 1, 3, "x.bvh");
  expect_same_hierarchy(bvh, cut);
  EXPECT_EQ(cut.num_frames, 2);
  EXPECT_EQ(cut.values, std::vector<double>(bvh.values.begin() + 9, bvh.values.end()));
  EXPECT_THAT_ERROR(data::cut_bvh(bvh, 2, 2, "x.bvh"), "x.bvh: frame range [2, 2) is not inside its 3 frames");
  EXPECT_THAT_ERROR(data::cut_bvh(bvh, 0, 4, "x.bvh"), "x.bvh: frame range [0, 4)");
}

TEST(BvhEdit, HalfwayFramesAreTheSlerpInEachJointsOrder) {
  // Hips turns about Z from 0 to 90 degrees and moves 10 cm; Head about Y from
  // 170 to 190 (written as -170: the short way crosses 180). At 60 fps the
  // middle frame is 45 degrees, 5 cm, and 180 degrees unwrapped next to 170.
  io::Bvh bvh = two_joint_bvh({{0, 90, 0, 0, 0, 0, 170, 0, 0}, {10, 90, 0, 90, 0, 0, -170, 0, 0}}, 1.0 / 30);
  io::Bvh up = data::resample_bvh(bvh, 60.0, "x.bvh");
  expect_same_hierarchy(bvh, up);
  ASSERT_EQ(up.num_frames, 3);
  EXPECT_NEAR(up.frame_time, 1.0 / 60, 1e-15);
  const std::array<double, 9> middle = {5, 90, 0, 45, 0, 0, 180, 0, 0};
  for (int c = 0; c < 9; ++c) EXPECT_NEAR(up.value(1, c), middle[c], 1e-9) << "channel " << c;
  for (int c = 0; c < 9; ++c) EXPECT_EQ(up.value(2, c), bvh.value(1, c)) << "channel " << c;
}

TEST(BvhEdit, OffGridFramesMatchTheAnalyticRotation) {
  // The Head turns at a constant rate about a tilted axis; its YXZ angles are
  // written at 30 fps, resampled to 45: every new frame is the rotation at its time.
  const double omega = 2.0;  // rad/s
  auto pose = [&](double t) {
    const double n = std::sqrt(14.0);
    torch::Tensor aa = torch::tensor({1 / n, 2 / n, 3 / n}, torch::kFloat64) * (omega * t);
    return motion::axis_angle_to_matrix(aa);
  };
  std::vector<std::array<double, 9>> frames;
  for (int f = 0; f < 31; ++f) {
    torch::Tensor e = motion::matrix_to_euler(pose(f / 30.0), "YXZ") * (180.0 / M_PI);
    frames.push_back({0, 90, 0, 0, 0, 0, e[0].item<double>(), e[1].item<double>(), e[2].item<double>()});
  }
  io::Bvh out = data::resample_bvh(two_joint_bvh(frames, 1.0 / 30), 45.0, "x.bvh");
  ASSERT_EQ(out.num_frames, 46);
  for (int64_t k = 0; k < out.num_frames; ++k) {
    torch::Tensor angles = torch::tensor({out.value(k, 6), out.value(k, 7), out.value(k, 8)}, torch::kFloat64);
    torch::Tensor got = motion::euler_to_matrix(angles * (M_PI / 180.0), "YXZ");
    EXPECT_LT(motion::geodesic_angle(got, pose(k / 45.0)).item<double>(), 1e-9) << "frame " << k;
  }
}

TEST(BvhEdit, RefusesBadRatesAndHugeResults) {
  io::Bvh bvh = two_joint_bvh({{0, 0, 0, 0, 0, 0, 0, 0, 0}, {1, 1, 1, 1, 1, 1, 1, 1, 1}}, 1.0 / 30);
  EXPECT_THAT_ERROR(data::resample_bvh(bvh, 0.0, "x.bvh"), "x.bvh: target fps must be positive");
  EXPECT_THAT_ERROR(data::resample_bvh(bvh, 1e12, "x.bvh"), "over the limit of");
  // A huge Frame Time asks for 3e10 frames at 30 fps: refused before allocating.
  bvh.frame_time = 1e9;
  EXPECT_THAT_ERROR(data::resample_bvh(bvh, 30.0, "x.bvh"), "gives 30000000001");
}

// What `funphase convert IN OUT` does with no options (cut to the whole
// range, nothing resampled, written, read back), on every BVH file of the
// shared data: the same joints, names, order, channel layouts, OFFSETs and
// End Sites, exactly, and every channel value within the writer's 5e-7.
TEST(BvhEdit, ConvertWithNoOptionsKeepsEveryFileOfTheSharedData) {
  namespace fs = std::filesystem;
  if (!fs::is_directory(shared_data())) GTEST_SKIP() << shared_data() << " is not there";
  const auto out = temp_dir("convert_every_file") / "copy.bvh";
  int64_t files = 0;
  for (const auto& entry : fs::recursive_directory_iterator(shared_data())) {
    if (!entry.is_regular_file() || entry.path().extension() != ".bvh") continue;
    SCOPED_TRACE(entry.path().string());
    const io::Bvh bvh = io::read_bvh(entry.path());
    const io::Bvh cut = data::cut_bvh(bvh, 0, bvh.num_frames, entry.path().string());
    expect_same_hierarchy(bvh, cut);
    ASSERT_EQ(cut.values, bvh.values);
    io::write_bvh(out, cut);
    const io::Bvh back = io::read_bvh(out);
    expect_same_hierarchy(bvh, back);
    ASSERT_EQ(back.values.size(), bvh.values.size());
    double worst = 0;
    for (size_t i = 0; i < bvh.values.size(); ++i) worst = std::max(worst, std::fabs(back.values[i] - bvh.values[i]));
    ASSERT_LE(worst, 5.0001e-7);  // half the 6th decimal, plus the doubles' own rounding
    ++files;
  }
  EXPECT_GE(files, 390);  // 342 Bandai Namco, 42 dog, 3 100STYLE, 4 chicken
}

TEST(BvhEdit, RealFilesKeepTheirJointsAndComeBackExactly) {
  // Bandai Namco's static joint_Root included: a file tool must not fold it.
  for (const auto& path : {bandai1_file(), dog_file(), style100_file(),
                           shared_data() / "truebones_chicken" / "Chicken_Walk.bvh"}) {
    if (!std::filesystem::exists(path)) GTEST_SKIP() << path << " is not there";
    SCOPED_TRACE(path.string());
    const io::Bvh bvh = io::read_bvh(path);
    const double fps = data::bvh_fps(bvh);
    io::Bvh same = data::resample_bvh(bvh, fps, path.string());
    expect_same_hierarchy(bvh, same);
    EXPECT_EQ(same.values, bvh.values);
    io::Bvh back = data::resample_bvh(data::resample_bvh(bvh, 2 * fps, path.string()), fps, path.string());
    expect_same_hierarchy(bvh, back);
    EXPECT_EQ(back.values, bvh.values);
  }
  EXPECT_EQ(io::read_bvh(bandai1_file()).joints[0].name, "joint_Root");
}
