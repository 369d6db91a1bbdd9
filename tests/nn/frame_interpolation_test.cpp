#include "funphase/nn/frame_interpolation.h"

#include <gtest/gtest.h>
#include <torch/torch.h>

namespace funphase::nn {
namespace {

TEST(FrameInterpolation, HandComputedValuesBetweenAndOutsideIrregularFrames) {
  // One row: frames at 0, 0.1 and 0.4 s carrying 1, 3 and 0.
  torch::Tensor values = torch::tensor({1.0f, 3.0f, 0.0f}).view({1, 3, 1});
  torch::Tensor times = torch::tensor({0.0f, 0.1f, 0.4f}).unsqueeze(0);
  torch::Tensor at = torch::tensor({-0.2f, 0.0f, 0.05f, 0.1f, 0.3f, 0.4f, 0.9f});
  torch::Tensor out = interpolate_frames(values, times, at);
  ASSERT_EQ(out.sizes(), torch::IntArrayRef({1, 7, 1}));
  // Held before the first frame and after the last; 0.3 s is two thirds of
  // the way from 3 (0.1 s) to 0 (0.4 s).
  const float expected[] = {1.0f, 1.0f, 2.0f, 3.0f, 1.0f, 0.0f, 0.0f};
  for (int n = 0; n < 7; ++n) EXPECT_NEAR(out[0][n][0].item<float>(), expected[n], 1e-5) << "sample " << n;
}

TEST(FrameInterpolation, ExactForLinearMotionPerRowAndPerFeature) {
  // Two rows with different frame subsets, values [B,T,2,3] linear in time:
  // v(t) = a + b·t per feature. Every sample inside the frames is exact.
  torch::manual_seed(2);
  torch::Tensor a = torch::randn({2, 1, 2, 3}), b = torch::randn({2, 1, 2, 3});
  torch::Tensor times = torch::tensor({{0.0f, 0.2f, 0.25f, 0.7f, 1.0f}, {0.0f, 0.5f, 0.6f, 0.9f, 1.0f}});
  torch::Tensor values = a + b * times.view({2, 5, 1, 1});
  torch::Tensor at = torch::linspace(0.0, 1.0, 13);
  torch::Tensor out = interpolate_frames(values, times, at);
  torch::Tensor truth = a + b * at.view({1, 13, 1, 1});
  EXPECT_TRUE(torch::allclose(out, truth, 1e-5, 1e-5));
}

TEST(FrameInterpolation, FramesAtTheirOwnTimesComeBackAndShiftsChangeNothing) {
  torch::manual_seed(3);
  torch::Tensor values = torch::randn({1, 6, 4});
  torch::Tensor times = torch::tensor({0.0f, 0.1f, 0.3f, 0.35f, 0.6f, 0.8f}).unsqueeze(0);
  EXPECT_TRUE(torch::allclose(interpolate_frames(values, times, times[0]), values, 1e-6, 1e-6));
  torch::Tensor at = torch::tensor({0.05f, 0.2f, 0.5f, 0.79f});
  EXPECT_TRUE(torch::allclose(interpolate_frames(values, times + 0.25, at + 0.25),
                              interpolate_frames(values, times, at), 1e-5, 1e-5));
}

TEST(FrameInterpolation, OneFrameIsHeldAndGradientsReachTheValues) {
  torch::Tensor single = torch::tensor({2.0f, -1.0f}).view({1, 1, 2});
  torch::Tensor held = interpolate_frames(single, torch::zeros({1, 1}), torch::tensor({-1.0f, 0.0f, 3.0f}));
  ASSERT_EQ(held.sizes(), torch::IntArrayRef({1, 3, 2}));
  EXPECT_TRUE(torch::allclose(held, single.expand({1, 3, 2})));
  // d/dv of the sample at 0.3 s between frames at 0.2 and 0.6 s: 0.75 and 0.25.
  torch::Tensor values = torch::zeros({1, 3, 1}, torch::requires_grad());
  torch::Tensor times = torch::tensor({0.0f, 0.2f, 0.6f}).unsqueeze(0);
  interpolate_frames(values, times, torch::tensor({0.3f})).sum().backward();
  torch::Tensor grad = values.grad().flatten();
  EXPECT_NEAR(grad[0].item<float>(), 0.0f, 1e-6);
  EXPECT_NEAR(grad[1].item<float>(), 0.75f, 1e-5);
  EXPECT_NEAR(grad[2].item<float>(), 0.25f, 1e-5);
}

}  // namespace
}  // namespace funphase::nn
