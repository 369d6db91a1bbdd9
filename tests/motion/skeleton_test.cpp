#include "funphase/motion/skeleton.h"

#include <gtest/gtest.h>
#include <torch/torch.h>

#include "funphase/core/error.h"
#include "hierarchy_scan.h"
#include "support/test_support.h"

using namespace funphase;
using namespace funphase::motion;

namespace {

// Hips -> Spine -> Head, Hips -> LeftLeg -> LeftFoot -> LeftToe.
Skeleton small_skeleton() {
  Skeleton s;
  s.names = {"Hips", "Spine", "Head", "LeftLeg", "LeftFoot", "LeftToe"};
  s.parents = {-1, 0, 1, 0, 3, 4};
  s.offsets = {{0, 90, 0}, {0, 10, 0}, {0, 20, 0}, {10, 0, 0}, {0, -40, 0}, {0, -5, 8}};
  s.euler_orders = std::vector<std::string>(6, "ZXY");
  return s;
}

std::vector<std::string> names_of(const Skeleton& s, const std::vector<int64_t>& joints) {
  std::vector<std::string> result;
  for (int64_t j : joints) result.push_back(s.names[static_cast<size_t>(j)]);
  return result;
}

}  // namespace

TEST(Skeleton, ValidateRejectsEachInconsistency) {
  {
    Skeleton s = small_skeleton();
    s.parents.pop_back();
    EXPECT_THROW(s.validate(), Error);
  }
  {
    Skeleton s = small_skeleton();
    s.offsets.push_back({0, 0, 0});
    EXPECT_THROW(s.validate(), Error);
  }
  {
    Skeleton s = small_skeleton();
    s.parents[2] = 4;  // parent after the child
    EXPECT_THROW(s.validate(), Error);
  }
  {
    Skeleton s = small_skeleton();
    s.parents[0] = 0;
    EXPECT_THROW(s.validate(), Error);
  }
  {
    Skeleton s = small_skeleton();
    s.names[3] = "Spine";
    EXPECT_THROW(s.validate(), Error);
  }
  {
    Skeleton s = small_skeleton();
    s.names[1] = "";
    EXPECT_THROW(s.validate(), Error);
  }
  {
    Skeleton s = small_skeleton();
    s.euler_orders[4] = "ZZY";
    EXPECT_THROW(s.validate(), Error);
  }
  {
    Skeleton s;
    EXPECT_THROW(s.validate(), Error);
  }
  EXPECT_NO_THROW(small_skeleton().validate());
}

TEST(Skeleton, IndexChildrenOffsetsAdjacency) {
  Skeleton s = small_skeleton();
  EXPECT_EQ(s.num_joints(), 6);
  EXPECT_EQ(s.index_of("LeftFoot"), 4);
  EXPECT_EQ(s.index_of("Tail"), -1);
  EXPECT_EQ(s.children(0), (std::vector<int64_t>{1, 3}));
  EXPECT_TRUE(s.children(5).empty());
  torch::Tensor offsets = s.offset_tensor(torch::kFloat64);
  EXPECT_EQ(offsets.sizes(), (std::vector<int64_t>{6, 3}));
  EXPECT_EQ(offsets.scalar_type(), torch::kFloat64);
  EXPECT_DOUBLE_EQ(offsets[5][2].item<double>(), 8.0);
  EXPECT_EQ(s.offset_tensor().scalar_type(), torch::kFloat32);
  torch::Tensor adj = s.adjacency();
  EXPECT_EQ(adj.sizes(), (std::vector<int64_t>{6, 6}));
  EXPECT_TRUE(torch::equal(adj, adj.t()));
  EXPECT_EQ(adj.diagonal().sum().item<float>(), 0.0f);
  EXPECT_EQ(adj.sum().item<float>(), 10.0f);  // 5 bones, both directions
  EXPECT_EQ(adj[4][5].item<float>(), 1.0f);
  EXPECT_EQ(adj[0][3].item<float>(), 1.0f);
  EXPECT_EQ(adj[2][3].item<float>(), 0.0f);
}

TEST(Skeleton, SameTopologyIgnoresOffsets) {
  Skeleton a = small_skeleton();
  Skeleton b = small_skeleton();
  b.offsets[3] = {12, 0, 0};
  EXPECT_TRUE(a.same_topology(b));
  b.parents[5] = 3;
  EXPECT_FALSE(a.same_topology(b));
  Skeleton c = small_skeleton();
  c.names[2] = "Neck";
  EXPECT_FALSE(a.same_topology(c));
}

TEST(FootJoints, ToesWinOverFeetAndPatternsAreCaseInsensitive) {
  Skeleton s = small_skeleton();
  EXPECT_EQ(find_foot_joints(s), (std::vector<int64_t>{5}));
  EXPECT_EQ(find_foot_joints(s, {"FOOT"}), (std::vector<int64_t>{4}));
  EXPECT_TRUE(find_foot_joints(s, {"wing"}).empty());
  EXPECT_TRUE(find_foot_joints(s, {}).empty());
  const auto& defaults = default_foot_patterns();
  for (const char* p : {"toe", "toes", "foot", "ankle", "hoof"}) {
    EXPECT_NE(std::find(defaults.begin(), defaults.end(), p), defaults.end()) << p;
  }
}

// The real skeletons in shared data (see */SOURCE.md there).
TEST(FootJoints, RealSkeletons) {
  const auto root = funphase::testing::shared_data();
  auto dog_file = funphase::testing::first_bvh(root / "mann_dog");
  auto bandai_file = funphase::testing::first_bvh(root / "bandai_namco");
  auto style_file = funphase::testing::first_bvh(root / "100style_sample");
  if (dog_file.empty() || bandai_file.empty() || style_file.empty()) GTEST_SKIP() << "no shared data at " << root;

  Skeleton dog = funphase::testing::scan_bvh_hierarchy(dog_file);
  ASSERT_EQ(dog.num_joints(), 21);
  EXPECT_NO_THROW(dog.validate());
  // The dog's front feet are called LeftHand/RightHand: the defaults find
  // the hind feet only, callers add "hand" for all four.
  EXPECT_EQ(names_of(dog, find_foot_joints(dog)), (std::vector<std::string>{"LeftFoot", "RightFoot"}));
  EXPECT_EQ(names_of(dog, find_foot_joints(dog, {"foot", "hand"})),
            (std::vector<std::string>{"LeftHand", "RightHand", "LeftFoot", "RightFoot"}));

  Skeleton bandai = funphase::testing::scan_bvh_hierarchy(bandai_file);
  ASSERT_EQ(bandai.num_joints(), 22);
  EXPECT_NO_THROW(bandai.validate());
  EXPECT_EQ(names_of(bandai, find_foot_joints(bandai)), (std::vector<std::string>{"Toes_L", "Toes_R"}));

  Skeleton style = funphase::testing::scan_bvh_hierarchy(style_file);
  ASSERT_EQ(style.num_joints(), 23);
  EXPECT_NO_THROW(style.validate());
  EXPECT_EQ(names_of(style, find_foot_joints(style)), (std::vector<std::string>{"RightToe", "LeftToe"}));
  EXPECT_EQ(style.euler_orders[1], "YXZ");
}
