#include "funphase/data/clip.h"

#include <gtest/gtest.h>

#include "data/data_test_util.h"
#include "funphase/core/error.h"
#include "funphase/motion/kinematics.h"
#include "funphase/motion/rotation.h"

using namespace funphase;
using namespace funphase::testing;
namespace fs = std::filesystem;

namespace {

// Largest distance (cm) between the positions of same-named joints of two files.
double max_position_gap(const io::Bvh& a, const io::Bvh& b) {
  auto pa = bvh_global_positions(a), pb = bvh_global_positions(b);
  EXPECT_EQ(pa.size(), pb.size());
  double worst = 0;
  for (size_t jb = 0; jb < b.joints.size(); ++jb) {
    size_t ja = 0;
    while (ja < a.joints.size() && a.joints[ja].name != b.joints[jb].name) ++ja;
    EXPECT_LT(ja, a.joints.size()) << b.joints[jb].name << " is not in the original";
    if (ja == a.joints.size()) continue;
    for (size_t f = 0; f < pa.size() && f < pb.size(); ++f)
      for (int k = 0; k < 3; ++k) worst = std::max(worst, std::abs(pa[f][ja][k] - pb[f][jb][k]));
  }
  return worst;
}

void expect_round_trip(const fs::path& file, int64_t expected_joints) {
  SCOPED_TRACE(file.string());
  io::Bvh original = io::read_bvh(file);
  data::Clip clip = data::clip_from_bvh(original, file.stem().string(), file.string());
  EXPECT_EQ(clip.num_joints(), expected_joints);
  EXPECT_EQ(clip.num_frames(), original.num_frames);
  // Through text, as a user's file would go.
  io::Bvh written = io::parse_bvh(io::format_bvh(data::clip_to_bvh(clip)), "round-trip");
  EXPECT_EQ(written.num_frames, original.num_frames);
  EXPECT_LT(max_position_gap(original, written), 1e-3);
}

const char* kTwoRoots =
    "HIERARCHY\nROOT A\n{\n OFFSET 0 0 0\n CHANNELS 3 Xposition Yposition Zposition\n"
    " End Site\n {\n  OFFSET 0 1 0\n }\n}\n"
    "ROOT B\n{\n OFFSET 0 0 0\n CHANNELS 3 Xposition Yposition Zposition\n"
    " End Site\n {\n  OFFSET 0 1 0\n }\n}\n"
    "MOTION\nFrames: 1\nFrame Time: 0.0333333\n0 0 0 0 0 0\n";

// A static ROOT turned 90 degrees about Y above a moving Hips with one child.
const char* kStaticRoot =
    "HIERARCHY\nROOT Reference\n{\n OFFSET 0 0 0\n CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation "
    "Yrotation\n JOINT Hips\n {\n  OFFSET 0 90 0\n  CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation "
    "Yrotation\n  JOINT Knee\n  {\n   OFFSET 10 0 0\n   CHANNELS 2 Xrotation Zrotation\n"
    "   End Site\n   {\n    OFFSET 0 -40 0\n   }\n  }\n }\n}\n"
    "MOTION\nFrames: 2\nFrame Time: 0.0166667\n"
    "1 0 0 0 0 90  0 90 0 0 0 0  0 0\n"
    "1 0 0 0 0 90  5 90 0 0 0 0  0 90\n";

}  // namespace

TEST(ClipFromBvh, SeveralRootsAreRejectedNamingTheFile) {
  io::Bvh bvh = io::parse_bvh(kTwoRoots, "two_roots.bvh");
  try {
    data::clip_from_bvh(bvh, "two_roots", "two_roots.bvh");
    FAIL() << "expected an error";
  } catch (const InputError& e) {
    EXPECT_EQ(e.file(), "two_roots.bvh");
    EXPECT_NE(std::string(e.what()).find("ROOT"), std::string::npos);
  }
}

TEST(ClipFromBvh, StaticRootIsFoldedIntoItsChild) {
  io::Bvh bvh = io::parse_bvh(kStaticRoot, "static_root.bvh");
  data::Clip clip = data::clip_from_bvh(bvh, "static_root", "static_root.bvh");
  ASSERT_EQ(clip.num_joints(), 2);
  EXPECT_EQ(clip.skeleton.names[0], "Hips");
  EXPECT_EQ(clip.skeleton.parents[0], -1);
  EXPECT_EQ(clip.skeleton.parents[1], 0);
  EXPECT_DOUBLE_EQ(clip.fps, 60.0);  // 0.0166667 snaps to 60
  // Frame 1: Hips translation (5, 90, 0) turned by Ry(90) is (0, 90, -5), plus the root's (1, 0, 0).
  auto root = clip.root_positions.to(torch::kFloat64);
  EXPECT_NEAR(root[1][0].item<double>(), 1.0, 1e-5);
  EXPECT_NEAR(root[1][1].item<double>(), 90.0, 1e-5);
  EXPECT_NEAR(root[1][2].item<double>(), -5.0, 1e-5);
  // The Hips rotation carries the root's 90 degrees about Y: Knee offset (10,0,0) lands at (0,0,-10) from Hips.
  auto fk = motion::forward_kinematics(motion::quat_to_matrix(clip.rotations), clip.root_positions, clip.skeleton);
  EXPECT_NEAR(fk.positions[1][1][0].item<double>(), 1.0, 1e-4);
  EXPECT_NEAR(fk.positions[1][1][2].item<double>(), -15.0, 1e-4);
  // Two rotation channels (X then Z) compose in file order: Rz(90) on frame 1.
  torch::Tensor expected = motion::euler_to_matrix(torch::tensor({{0.0, 0.0, M_PI / 2}}, torch::kFloat64), "XYZ");
  EXPECT_TRUE(torch::allclose(motion::quat_to_matrix(clip.rotations[1][1].unsqueeze(0)).to(torch::kFloat64),
                              expected, 1e-5, 1e-5));
}

TEST(ClipFromBvh, MovingRootWithoutTranslatingChildIsKept) {
  // A 6-channel Hips over 3-channel children: nothing to fold.
  io::Bvh bvh = io::read_bvh(dog_file());
  data::Clip clip = data::clip_from_bvh(bvh, "dog", dog_file().string());
  EXPECT_EQ(clip.num_joints(), 21);
  EXPECT_EQ(clip.skeleton.names[0], "Hips");
  EXPECT_DOUBLE_EQ(clip.fps, 60.0);
}

TEST(ClipToBvh, RootGetsSixChannelsOthersThree) {
  io::Bvh bvh = io::parse_bvh(kStaticRoot, "static_root.bvh");
  io::Bvh out = data::clip_to_bvh(data::clip_from_bvh(bvh, "s", "s"));
  ASSERT_EQ(out.joints.size(), 2u);
  EXPECT_EQ(out.joints[0].channels.size(), 6u);
  EXPECT_EQ(out.joints[0].channels[0], io::Channel::Xposition);
  EXPECT_EQ(out.joints[0].channels[3], io::Channel::Zrotation);  // the file's ZXY order
  EXPECT_EQ(out.joints[1].channels.size(), 3u);
  EXPECT_EQ(out.joints[1].end_sites.size(), 1u);
  EXPECT_LT(max_position_gap(bvh, out), 1e-3);
}

TEST(ClipRoundTrip, BandaiNamcoDataset1WithMovingJointRoot) {
  // walk_normal_002 is one of the clips whose joint_Root moves.
  expect_round_trip(bandai1_file(), 21);
}

TEST(ClipRoundTrip, BandaiNamcoDataset1StaticRoot) { expect_round_trip(bandai1_file("dataset-1_bow_active_001"), 21); }

TEST(ClipRoundTrip, BandaiNamcoDataset2) { expect_round_trip(bandai2_file(), 21); }

TEST(ClipRoundTrip, MannDog) { expect_round_trip(dog_file(), 21); }

TEST(ClipRoundTrip, Style100) { expect_round_trip(style100_file(), 23); }

TEST(ValidateClip, RejectsShapeMismatch) {
  data::Clip clip = walking_clip("w", 4, 3, 0.0, 1.0);
  EXPECT_NO_THROW(data::validate_clip(clip));
  data::Clip bad = clip;
  bad.root_positions = torch::zeros({3, 3});
  EXPECT_THROW(data::validate_clip(bad), Error);
  bad = clip;
  bad.fps = 0;
  EXPECT_THROW(data::validate_clip(bad), Error);
  bad = clip;
  bad.rotations = clip.rotations.clone();
  bad.rotations[0][0][0] = std::nanf("");
  EXPECT_THROW(data::validate_clip(bad), Error);
}
