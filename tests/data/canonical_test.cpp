#include "funphase/data/canonical.h"

#include <algorithm>

#include <gtest/gtest.h>

#include "data/data_test_util.h"
#include "funphase/data/loaders.h"
#include "funphase/data/synthetic.h"
#include "funphase/motion/kinematics.h"
#include "funphase/motion/rotation.h"

using namespace funphase;
using namespace funphase::testing;

namespace {

torch::Tensor positions_of(const data::Clip& clip) {
  return motion::forward_kinematics(motion::quat_to_matrix(clip.rotations), clip.root_positions, clip.skeleton)
      .positions;
}

motion::Skeleton named(std::vector<std::string> names) {
  motion::Skeleton s;
  for (size_t j = 0; j < names.size(); ++j) {
    s.names.push_back(names[j]);
    s.parents.push_back(j == 0 ? -1 : 0);
    s.offsets.push_back({0, 0, 0});
    s.euler_orders.push_back("ZXY");
    s.end_sites.push_back({});
  }
  return s;
}

}  // namespace

TEST(FacingJoints, FindsHipsBeforeShouldersAndUnderstandsSideMarkers) {
  auto bandai = named({"Hips", "Shoulder_L", "Shoulder_R", "UpperLeg_L", "UpperLeg_R"});
  auto f = data::find_facing_joints(bandai);
  EXPECT_EQ(f.left, 3);
  EXPECT_EQ(f.right, 4);
  auto dog = named({"Hips", "LeftShoulder", "RightShoulder", "LeftUpLeg", "RightUpLeg"});
  f = data::find_facing_joints(dog);
  EXPECT_EQ(f.left, 3);
  EXPECT_EQ(f.right, 4);
  auto arms_only = named({"Root", "l_clavicle", "r_clavicle"});
  f = data::find_facing_joints(arms_only);
  EXPECT_EQ(f.left, 1);
  EXPECT_EQ(f.right, 2);
  // 3ds Max Biped names (Truebones Zoo): the side between underscores.
  auto biped = named({"Hips", "Bip01_Pelvis", "Bip01_R_Thigh", "Bip01_L_Thigh"});
  f = data::find_facing_joints(biped);
  EXPECT_EQ(f.left, 3);
  EXPECT_EQ(f.right, 2);
  auto none = named({"Root", "Spine", "Head"});
  EXPECT_FALSE(data::find_facing_joints(none).found());
  // A left joint with no right twin is no pair.
  EXPECT_FALSE(data::find_facing_joints(named({"Root", "LeftHip", "RightKnee"})).found());
}

TEST(FacingJoints, RealSkeletons) {
  auto style = data::load_clips(style100_file()).at(0).skeleton;
  auto f = data::find_facing_joints(style);
  EXPECT_EQ(style.names[f.left], "LeftHip");
  EXPECT_EQ(style.names[f.right], "RightHip");
  auto bandai = data::load_clips(bandai1_file()).at(0).skeleton;
  f = data::find_facing_joints(bandai);
  EXPECT_EQ(bandai.names[f.left], "UpperLeg_L");
  EXPECT_EQ(bandai.names[f.right], "UpperLeg_R");
  auto chicken = data::load_clips(chicken_file()).at(0).skeleton;
  f = data::find_facing_joints(chicken);
  EXPECT_EQ(chicken.names[f.left], "Bip01_L_Thigh");
  EXPECT_EQ(chicken.names[f.right], "Bip01_R_Thigh");
}

TEST(Facing, HipsGiveForwardAndRootAxisIsTheFallback) {
  // Left hip at +X, right at -X: facing +Z.
  torch::Tensor pos = torch::tensor({{0.0, 90.0, 0.0}, {10.0, 85.0, 0.0}, {-10.0, 85.0, 0.0}}).view({1, 3, 3});
  torch::Tensor identity = torch::tensor({{1.0, 0.0, 0.0, 0.0}});
  torch::Tensor f = data::facing_directions(pos, identity, {1, 2});
  EXPECT_TRUE(torch::allclose(f, torch::tensor({{0.0, 0.0, 1.0}}), 1e-6, 1e-6));
  // Fallback: root turned 90 degrees about Y faces +X.
  torch::Tensor turned = torch::tensor({{std::cos(M_PI / 4), 0.0, std::sin(M_PI / 4), 0.0}});
  f = data::facing_directions(pos, turned, {});
  EXPECT_TRUE(torch::allclose(f, torch::tensor({{1.0, 0.0, 0.0}}), 1e-6, 1e-6));
  EXPECT_NEAR(data::facing_yaw(f).item<double>(), M_PI / 2, 1e-6);
}

TEST(Facing, RealWalksFaceTheirDirectionOfTravel) {
  // Bandai walk and a 100STYLE forward walk: the hips' facing agrees with the root velocity.
  for (const auto& file : {bandai1_file("dataset-1_walk_normal_001"), style100_file()}) {
    data::Clip clip = data::load_clips(file).at(0);
    torch::Tensor pos = positions_of(clip);
    auto facing = data::facing_directions(pos, clip.rotations.select(1, 0), data::find_facing_joints(clip.skeleton));
    const int64_t step = static_cast<int64_t>(clip.fps / 2);  // half-second displacements smooth the sway
    torch::Tensor velocity = clip.root_positions.slice(0, step) - clip.root_positions.slice(0, 0, -step);
    velocity.select(1, 1).zero_();
    torch::Tensor speed = velocity.norm(2, -1);
    torch::Tensor moving = speed > 20.0;  // > 40 cm/s
    ASSERT_GT(moving.sum().item<int64_t>(), 10) << file;
    torch::Tensor cosine = (facing.slice(0, 0, -step) * velocity).sum(-1) / speed.clamp_min(1e-6);
    EXPECT_GT(cosine.masked_select(moving).mean().item<double>(), 0.8) << file;
  }
}

// The Truebones chicken walks in place, so it has no direction of travel to
// check against; its head is ahead of its hips (a bird's body is level).
TEST(Facing, TheChickensFacingFromItsThighsPointsToItsHead) {
  data::Clip clip = data::load_clips(chicken_file()).at(0);
  torch::Tensor pos = positions_of(clip);
  const auto& names = clip.skeleton.names;
  const int64_t head = std::find(names.begin(), names.end(), "Bip01_Head") - names.begin();
  const int64_t pelvis = std::find(names.begin(), names.end(), "Bip01_Pelvis") - names.begin();
  ASSERT_LT(head, clip.skeleton.num_joints());
  torch::Tensor ahead = pos.select(1, head) - pos.select(1, pelvis);
  ahead.select(1, 1).zero_();
  ahead = ahead / ahead.norm(2, -1, true);
  auto facing = data::facing_directions(pos, clip.rotations.select(1, 0), data::find_facing_joints(clip.skeleton));
  // Before its Biped names were read, the root's +Z was the facing: about
  // square to the head (mean cosine -0.03).
  EXPECT_GT((facing * ahead).sum(-1).min().item<double>(), 0.95);
}

TEST(Canonicalize, WalkAlongXBecomesWalkAlongZFromTheOrigin) {
  // Facing +X (yaw 90 degrees), walking 3 cm per frame along +X from (5, 90, -3).
  data::Clip clip = walking_clip("x_walk", 30, 6, M_PI / 2, 3.0);
  torch::Tensor pos = positions_of(clip);
  auto c = data::canonicalize(clip.rotations, clip.root_positions, pos, data::find_facing_joints(clip.skeleton));
  EXPECT_NEAR(c.yaw, M_PI / 2, 1e-5);
  EXPECT_NEAR(c.origin_x, 5.0, 1e-5);
  EXPECT_NEAR(c.origin_z, -3.0, 1e-5);
  torch::Tensor root = c.root_positions.to(torch::kFloat64);
  EXPECT_NEAR(root[0][0].item<double>(), 0.0, 1e-5);
  EXPECT_NEAR(root[0][1].item<double>(), 90.0, 1e-5);  // height kept
  EXPECT_NEAR(root[0][2].item<double>(), 0.0, 1e-5);
  torch::Tensor z = torch::arange(30, torch::kFloat64) * 3.0;
  EXPECT_TRUE(torch::allclose(root.select(1, 2), z, 0, 1e-4));
  EXPECT_LT(root.select(1, 0).abs().max().item<double>(), 1e-4);
  // The root now has no yaw left at frame 0 (identity), and positions are FK of the new rotations.
  EXPECT_TRUE(torch::allclose(c.rotations[0][0], torch::tensor({1.0f, 0.0f, 0.0f, 0.0f}), 0, 1e-6));
  torch::Tensor refk = motion::forward_kinematics(motion::quat_to_matrix(c.rotations), c.root_positions,
                                                  clip.skeleton).positions;
  EXPECT_TRUE(torch::allclose(refk, c.positions, 0, 1e-3));
  // Only the root rotation changes.
  EXPECT_TRUE(torch::equal(c.rotations.slice(1, 1), clip.rotations.slice(1, 1)));
}

TEST(Canonicalize, SyntheticGaitAlongXWalksAlongZ) {
  data::Clip clip = data::synthesize_gait(data::default_gait_styles().at(0), 2.0, 60.0, 7, M_PI / 2);
  torch::Tensor pos = positions_of(clip);
  auto c = data::canonicalize(clip.rotations, clip.root_positions, pos, data::find_facing_joints(clip.skeleton));
  torch::Tensor root = c.root_positions.to(torch::kFloat64);
  EXPECT_NEAR(root[0][0].item<double>(), 0.0, 1e-4);
  EXPECT_NEAR(root[0][2].item<double>(), 0.0, 1e-4);
  const double travelled = root[-1][2].item<double>();
  EXPECT_GT(travelled, 0.5 * 2.0 * data::default_gait_styles().at(0).speed_cm_s);
  // Sideways drift (sway, the pelvis twist at frame 0) stays small next to the distance walked.
  EXPECT_LT(std::abs(root[-1][0].item<double>()), 0.3 * travelled);
}

// canonicalize_windows on a stack of windows gives each window what
// canonicalize gives it alone, to the bit: float32 and float64, facing from
// the hips (a synthetic gait) and from the root's axis (a skeleton without
// sides), windows that turn as they go.
TEST(Canonicalize, WindowsTogetherEqualEachAlone) {
  for (const bool sided : {true, false}) {
    for (const auto dtype : {torch::kFloat32, torch::kFloat64}) {
      SCOPED_TRACE(std::string(sided ? "hips" : "root axis") + (dtype == torch::kFloat32 ? ", float32" : ", float64"));
      data::Clip clip = sided ? data::synthesize_gait(data::default_gait_styles().at(1), 3.0, 30.0, 5, 0.7)
                              : walking_clip("plain", 90, 5, 0.3, 2.0);
      if (!sided) {  // names that say no side, and a root that turns as it goes
        for (size_t j = 0; j < clip.skeleton.names.size(); ++j) clip.skeleton.names[j] = "joint" + std::to_string(j);
        const torch::Tensor yaw = 0.3 + 0.05 * torch::arange(clip.num_frames(), torch::kFloat64);
        clip.rotations.select(1, 0).select(1, 0).copy_((yaw / 2).cos());
        clip.rotations.select(1, 0).select(1, 2).copy_((yaw / 2).sin());
      }
      const data::FacingJoints joints = data::find_facing_joints(clip.skeleton);
      ASSERT_EQ(joints.found(), sided);
      const torch::Tensor rotations = clip.rotations.to(dtype), root = clip.root_positions.to(dtype);
      const torch::Tensor positions = positions_of(clip).to(dtype);
      std::vector<torch::Tensor> r, p, q;
      for (int64_t start : {0, 7, 19, 33, 50}) {
        r.push_back(rotations.narrow(0, start, 30));
        p.push_back(root.narrow(0, start, 30));
        q.push_back(positions.narrow(0, start, 30));
      }
      const auto together = data::canonicalize_windows(torch::stack(r), torch::stack(p), torch::stack(q), joints);
      for (size_t k = 0; k < r.size(); ++k) {
        const auto alone = data::canonicalize(r[k], p[k], q[k], joints);
        const auto i = static_cast<int64_t>(k);
        EXPECT_TRUE(torch::equal(together.rotations[i], alone.rotations)) << "window " << k;
        EXPECT_TRUE(torch::equal(together.root_positions[i], alone.root_positions)) << "window " << k;
        EXPECT_TRUE(torch::equal(together.positions[i], alone.positions)) << "window " << k;
      }
    }
  }
}
