#include "funphase/data/mirror.h"

#include <string>
#include <tuple>
#include <vector>

#include <gtest/gtest.h>

#include "data/data_test_util.h"
#include "funphase/data/dataset.h"
#include "funphase/data/loaders.h"
#include "funphase/data/sides.h"
#include "funphase/motion/kinematics.h"
#include "funphase/motion/rotation.h"

using namespace funphase;
using namespace funphase::testing;

namespace {

motion::Skeleton tree(std::vector<std::string> names, std::vector<int64_t> parents) {
  motion::Skeleton s;
  s.name = "hand-built";
  for (size_t j = 0; j < names.size(); ++j) {
    s.names.push_back(names[j]);
    s.parents.push_back(parents[j]);
    s.offsets.push_back({0, 0, 0});
    s.euler_orders.push_back("ZXY");
    s.end_sites.push_back({});
  }
  return s;
}

torch::Tensor mirror_x() { return torch::diag(torch::tensor({-1.0, 1.0, 1.0}, torch::kFloat64)); }

// Three Bandai Namco clips (a walk, a run, a dash: one cycle each), all
// train: what the mirror maps are estimated from.
data::MotionDataset bandai_dataset() {
  std::vector<data::Clip> clips;
  for (const char* stem : {"dataset-1_walk_normal_002", "dataset-1_run_normal_001", "dataset-1_dash_normal_001"})
    clips.push_back(data::load_clips(bandai1_file(stem)).at(0));
  data::DatasetOptions options;
  options.fps = 30;
  options.window_frames = 16;  // the clips are one cycle each, 20-31 frames
  options.stride = 2;
  options.val_fraction = 0;
  options.test_fraction = 0;
  return data::MotionDataset(std::move(clips), options);
}

}  // namespace

// Each rule of sides.h: the side, and the key a joint shares with its partner.
TEST(SidedName, ReadsEveryMarkerAndKeepsTheRestAsTheKey) {
  const std::vector<std::tuple<std::string, data::Side, std::string>> cases = {
      {"LeftUpLeg", data::Side::Left, "upleg"},
      {"RightHand", data::Side::Right, "hand"},
      {"UpperArm_L", data::Side::Left, "upperarm"},
      {"upperarm.R", data::Side::Right, "upperarm"},
      {"Hand_R", data::Side::Right, "hand"},
      {"upperarm.L", data::Side::Left, "upperarm"},
      {"L_Toe", data::Side::Left, "toe"},
      {"R_Toe", data::Side::Right, "toe"},
      {"Bip01_L_Thigh", data::Side::Left, "bip01_thigh"},
      {"Bip01_R_Thigh", data::Side::Right, "bip01_thigh"},
      {"BN_Finger_R_01", data::Side::Right, "bn_finger_01"},
      {"Bip01_Spine", data::Side::None, "bip01_spine"},
      {"Hips", data::Side::None, "hips"},
      {"Bip01_L_Arm_R_x", data::Side::Left, "bip01_arm_r_x"},  // "_L_" is looked for first
  };
  for (const auto& [name, side, key] : cases) {
    const auto read = data::sided_name(name);
    EXPECT_EQ(read.side, side) << name;
    EXPECT_EQ(read.key, key) << name;
  }
}

TEST(MirrorPartners, PairsJointsByTheirSidesAndKeepsTheMidline) {
  auto s = tree({"Hips", "LeftUpLeg", "RightUpLeg", "Spine", "UpperArm_L", "UpperArm_R", "L_Toe", "R_Toe"},
                {-1, 0, 0, 0, 3, 3, 1, 2});
  EXPECT_EQ(data::mirror_partners(s), (std::vector<int64_t>{0, 2, 1, 3, 5, 4, 7, 6}));
}

TEST(MirrorPartners, RefusesSkeletonsWhoseMirrorImageIsNotTheSameTree) {
  EXPECT_NE(error_message([] { data::mirror_partners(tree({"Hips", "Spine", "Head"}, {-1, 0, 1})); })
                .find("no joint name says its side"),
            std::string::npos);
  EXPECT_NE(error_message([] { data::mirror_partners(tree({"Hips", "LeftLeg", "Spine"}, {-1, 0, 0})); })
                .find("joint 'LeftLeg' names a side but no joint of the other side matches it"),
            std::string::npos);
  // The right hand hangs from the right arm, the left hand from the spine.
  const auto crooked = tree({"Hips", "LeftArm", "RightArm", "LeftHand", "RightHand"}, {-1, 0, 0, 0, 2});
  EXPECT_NE(error_message([&] { data::mirror_partners(crooked); }).find("hang from joints that are not mirror images"),
            std::string::npos);
}

// Poses built symmetric under chosen reflections: the estimate must find them.
TEST(MirrorEstimate, FindsTheReflectionsOfExactlySymmetricPoses) {
  torch::manual_seed(3);
  // Hips (root, facing +Z), LeftHip, RightHip: local = global below the root.
  const auto s_star = torch::tensor({0.0, 0.0, 1.0, 0.0, 1.0, 0.0, 1.0, 0.0, 0.0}, torch::kFloat64).view({3, 3});
  ASSERT_NEAR(torch::det(s_star).item<double>(), -1.0, 1e-9);  // x <-> z
  const auto left = motion::axis_angle_to_matrix(0.3 * torch::randn({50, 3}, torch::kFloat64));
  // The root is its own mirror image under M (identity rest), so left' = M^T-conjugated...: with
  // S_root = M, L'_right = S_root^T L_left S_right = M L_left S*.
  const auto right = mirror_x().matmul(left).matmul(s_star);
  const auto hips = torch::eye(3, torch::kFloat64).expand({50, 3, 3});
  data::MirrorEstimate estimate({0, 2, 1});
  estimate.add(torch::stack({hips, left, right}, 1));
  const auto map = estimate.finish(tree({"Hips", "LeftHip", "RightHip"}, {-1, 0, 0}));  // bones of length 0
  EXPECT_EQ(map.frames, 50);
  EXPECT_TRUE(torch::equal(map.reflections[0], mirror_x().to(torch::kFloat32)));
  EXPECT_TRUE(torch::equal(map.reflections[2], s_star.to(torch::kFloat32)));     // S_R = S*
  EXPECT_TRUE(torch::equal(map.reflections[1], s_star.t().to(torch::kFloat32)));  // S_L = S*^T
  for (double a : map.agreement) EXPECT_NEAR(a, 3.0, 1e-9);
}

// On real capture: the mirrored window's joints are where the original's
// partners are, reflected (Bandai Namco's bones are left-right symmetric to
// a few hundredths of a centimetre, its joint frames are not), and mirroring
// twice gives the motion back.
TEST(MirrorMotion, PutsEveryJointOfRealCaptureWhereItsPartnerWasReflected) {
  const auto dataset = bandai_dataset();
  const auto& map = dataset.mirror_map(0);
  for (size_t j = 0; j < map.agreement.size(); ++j)
    EXPECT_GT(map.agreement[j], 2.5) << dataset.skeletons()[0].names[j];
  const auto partner = torch::tensor(map.partner, torch::kInt64);
  for (const auto& ref : dataset.windows(data::Split::Train)) {
    data::WindowRef mirrored_ref = ref;
    mirrored_ref.mirrored = true;
    const auto original = dataset.window(ref), mirrored = dataset.window(mirrored_ref);
    const auto expected = original.positions.index_select(1, partner) * torch::tensor({-1.0f, 1.0f, 1.0f});
    ASSERT_LT((mirrored.positions - expected).abs().max().item<double>(), 0.5) << "window at " << ref.start;
    ASSERT_TRUE(torch::allclose(mirrored.root, original.root * torch::tensor({-1.0f, 1.0f, 1.0f})));
  }
  const auto window = dataset.window(dataset.windows(data::Split::Train).at(7));
  const auto local = motion::sixd_to_matrix(window.rot6d);
  const auto& parents = dataset.skeletons()[0].parents;
  const auto once = data::mirror_motion(local, window.root, parents, map);
  const auto twice = data::mirror_motion(once.local_rotations, once.root_positions, parents, map);
  EXPECT_LT((twice.local_rotations - local).abs().max().item<double>(), 1e-5);
  EXPECT_TRUE(torch::allclose(twice.root_positions, window.root));
  EXPECT_GT((once.local_rotations - local).abs().max().item<double>(), 0.1);  // and once is not the identity
}

TEST(MirrorMotion, AWindowOfASkeletonThatCannotBeMirroredIsRefusedByName) {
  data::Clip clip;
  clip.name = "stick";
  clip.skeleton = tree({"Hips", "Spine"}, {-1, 0});
  clip.skeleton.name = "sticks";
  clip.skeleton.offsets[1] = {0, 10, 0};
  clip.rotations = torch::zeros({40, 2, 4});
  clip.rotations.select(2, 0).fill_(1.0);
  clip.root_positions = torch::zeros({40, 3});
  data::DatasetOptions options;
  options.window_frames = 30;
  options.val_fraction = 0;
  options.test_fraction = 0;
  const data::MotionDataset dataset({clip}, options);
  data::WindowRef ref;
  ref.mirrored = true;
  EXPECT_NE(error_message([&] { dataset.window(ref); }).find("cannot mirror windows: skeleton 'sticks': no joint name"),
            std::string::npos);
  ref.mirrored = false;
  EXPECT_NO_THROW(dataset.window(ref));
}

// Truebones Zoo names its sides the 3ds Max Biped way (Bip01_L_Thigh,
// BN_Finger_R_01): every such joint pairs with the same name on the other
// side, and the tail, spine and head are their own images.
TEST(MirrorPartners, PairsTheBipedNamesOfATruebonesChicken) {
  const auto skeleton = data::load_clips(chicken_file()).at(0).skeleton;
  const auto partner = data::mirror_partners(skeleton);
  int64_t sided = 0;
  for (size_t j = 0; j < partner.size(); ++j) {
    std::string name = skeleton.names[j], expected = name;
    for (auto [from, to] : {std::pair{"_L_", "_R_"}, std::pair{"_R_", "_L_"}}) {
      const size_t at = name.find(from);
      if (at != std::string::npos) expected = name.substr(0, at) + to + name.substr(at + 3);
    }
    sided += expected != name;
    EXPECT_EQ(skeleton.names[partner[j]], expected) << name;
  }
  EXPECT_EQ(sided, 28);  // 2 x (12 leg and toe joints + 2 wing joints)
}

// The mirror maps estimated from the chicken's own clips put each mirrored
// joint where its partner was, reflected, up to what the rig itself leaves
// off the midline: Bip01_Spine's bone (2.495, 0.440, -0.351) leans 0.351 cm
// sideways, so the spine and what it carries (neck, head, wings) land 2 x
// 0.351 cm from their reflected partners. The thighs' own small asymmetry
// partly cancels it on the legs (measured 0.24-0.33 cm), and nothing
// lands farther than the spine (measured, on these clips: a spine turned far
// from the pelvis could add up to the sum of both offsets).
TEST(MirrorMotion, MirrorsTheTruebonesChickenUpToItsRigsAsymmetry) {
  std::vector<data::Clip> clips;
  for (const char* stem : {"Chicken_Walk", "Chicken_IdlePecking", "Chicken_EggLaying"})
    clips.push_back(data::load_clips(chicken_file(stem)).at(0));
  data::DatasetOptions options;
  options.fps = 30;
  options.window_frames = 30;
  options.stride = 10;
  options.val_fraction = 0;
  options.test_fraction = 0;
  const data::MotionDataset dataset(std::move(clips), options);
  const auto& map = dataset.mirror_map(0);
  for (size_t j = 0; j < map.agreement.size(); ++j)
    EXPECT_GT(map.agreement[j], 2.5) << dataset.skeletons()[0].names[j];
  EXPECT_NEAR(largest_mirror_miss_cm(dataset), 2 * 0.350589, 0.005);
}
