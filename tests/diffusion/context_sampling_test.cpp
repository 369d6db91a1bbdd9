// reduce_to_context: what each kind of partial-motion context keeps of a
// window, read back from inputs whose values name their own frame and joint.
#include <gtest/gtest.h>

#include <algorithm>
#include <map>
#include <set>
#include <string>
#include <vector>

#include "funphase/diffusion/context_sampling.h"

using namespace funphase;
using funphase::diffusion::ContextKind;

namespace {

constexpr int64_t kB = 2, kW = 30, kJ = 7;

// rot6d[b, t, j] = (t, j, b, 0, 0, 0); root[b, t] = (t, 0, 0); times = t / 30;
// joint_codes[b, j] = (j, j); every joint real.
nn::MotionInput numbered_input() {
  nn::MotionInput in;
  auto t = torch::arange(kW, torch::kFloat32).view({1, kW, 1}).expand({kB, kW, kJ});
  auto j = torch::arange(kJ, torch::kFloat32).view({1, 1, kJ}).expand({kB, kW, kJ});
  auto b = torch::arange(kB, torch::kFloat32).view({kB, 1, 1}).expand({kB, kW, kJ});
  in.rot6d = torch::stack({t, j, b, torch::zeros_like(t), torch::zeros_like(t), torch::zeros_like(t)}, -1);
  in.root = torch::stack({t.select(2, 0), torch::zeros({kB, kW}), torch::zeros({kB, kW})}, -1);
  in.times = torch::arange(kW, torch::kFloat32).div(30.0).view({1, kW}).expand({kB, kW}).contiguous();
  auto codes = torch::arange(kJ, torch::kFloat32).view({1, kJ, 1}).expand({kB, kJ, 2});
  in.joint_codes = codes.contiguous();
  in.joint_mask = torch::ones({kB, kJ}, torch::kBool);
  return in;
}

std::vector<int64_t> as_ints(const torch::Tensor& t) {
  std::vector<int64_t> out;
  for (int64_t i = 0; i < t.numel(); ++i) out.push_back(static_cast<int64_t>(t.reshape({-1})[i].item<float>()));
  return out;
}

}  // namespace

TEST(ContextSampling, EachKindKeepsWhatItSays) {
  std::mt19937_64 rng(11);
  std::map<ContextKind, int> drawn;
  const int64_t min_joints = 5;  // the smallest skeleton of the batch: joints 5 and 6 are not everyone's
  for (int draw = 0; draw < 300; ++draw) {
    nn::MotionInput in = numbered_input();
    const ContextKind kind = diffusion::reduce_to_context(in, rng, kW, min_joints, torch::kCPU);
    ++drawn[kind];
    SCOPED_TRACE(std::string(diffusion::context_kind_name(kind)) + " draw " + std::to_string(draw));
    // Frames kept, read from rot6d's first value; the other tensors must agree.
    const auto frames = as_ints(in.rot6d.select(0, 0).select(1, 0).select(1, 0));
    const auto joints = as_ints(in.rot6d.select(0, 0).select(0, 0).select(1, 1));
    ASSERT_EQ(as_ints(in.root.select(0, 1).select(1, 0)), frames);
    ASSERT_TRUE(torch::allclose(in.times.select(0, 1) * 30, torch::tensor(std::vector<float>(frames.begin(), frames.end()))));
    ASSERT_EQ(as_ints(in.joint_codes.select(0, 1).select(1, 0)), joints);
    ASSERT_EQ(in.joint_mask.size(1), static_cast<int64_t>(joints.size()));
    ASSERT_EQ(as_ints(in.rot6d.select(1, 0).select(1, 0).select(1, 2)), (std::vector<int64_t>{0, 1}));  // rows stay
    const std::vector<int64_t> all_joints = {0, 1, 2, 3, 4, 5, 6};
    if (kind == ContextKind::Prefix) {
      const int64_t L = static_cast<int64_t>(frames.size());
      EXPECT_GE(L, kW / 4);
      EXPECT_LE(L, kW - 1);
      for (int64_t k = 0; k < L; ++k) EXPECT_EQ(frames[static_cast<size_t>(k)], k);
      EXPECT_EQ(joints, all_joints);
    } else if (kind == ContextKind::Keyframes) {
      ASSERT_GE(frames.size(), 2u);
      EXPECT_EQ(frames.back(), kW - 1);
      // One spacing between all but the last, 2..W/3, starting within it.
      const int64_t every = frames[1] - frames[0];
      EXPECT_GE(every, 2);
      EXPECT_LE(every, kW / 3);
      EXPECT_LT(frames[0], every);
      for (size_t i = 1; i + 1 < frames.size(); ++i) EXPECT_EQ(frames[i] - frames[i - 1], every);
      EXPECT_GT(frames.back() - frames[frames.size() - 2], 0);
      EXPECT_LE(frames.back() - frames[frames.size() - 2], every);
      EXPECT_EQ(joints, all_joints);
    } else {
      EXPECT_EQ(static_cast<int64_t>(frames.size()), kW);
      ASSERT_GE(joints.size(), 1u);  // round(0.2 * 5) = 1 .. round(0.8 * 5) = 4
      EXPECT_LE(joints.size(), 4u);
      EXPECT_LT(joints.back(), min_joints);
      EXPECT_EQ(std::set<int64_t>(joints.begin(), joints.end()).size(), joints.size());
      EXPECT_TRUE(std::is_sorted(joints.begin(), joints.end()));
    }
  }
  // Uniform over the three kinds: 100 expected each, 3 sigma about 25.
  for (auto kind : {ContextKind::Prefix, ContextKind::Keyframes, ContextKind::Joints}) {
    EXPECT_GT(drawn[kind], 75) << diffusion::context_kind_name(kind);
    EXPECT_LT(drawn[kind], 125) << diffusion::context_kind_name(kind);
  }
}
