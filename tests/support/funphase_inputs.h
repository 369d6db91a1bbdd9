// Inputs for FunPhase model tests (tests/nn/funphase_*_test.cpp): a chain
// skeleton's Laplacian joint codes and a random window at 60 fps. Shared
// here, not copied, because a unity build compiles the test files of a
// target as one translation unit.
#pragma once

#include <cstdint>

#include <torch/torch.h>

#include "funphase/nn/funphase_model.h"
#include "funphase/nn/graph_encoding.h"

namespace funphase::testing {

// Laplacian codes [J, dim] (float32) of a chain 0-1-...-(J-1).
inline torch::Tensor chain_codes(int64_t joints, int64_t dim) {
  torch::Tensor a = torch::zeros({joints, joints});
  for (int64_t j = 1; j < joints; ++j) a[j - 1][j] = a[j][j - 1] = 1;
  return nn::laplacian_encoding(a, dim).to(torch::kFloat32);
}

// A batch of standard-normal windows of `frames` frames at 60 fps on the
// chain skeleton, every joint present; the seed fixes torch's generator.
inline nn::MotionInput random_input(const nn::FunPhaseConfig& c, int64_t batch, int64_t frames, int64_t joints,
                                    uint64_t seed) {
  torch::manual_seed(seed);
  nn::MotionInput in;
  in.rot6d = torch::randn({batch, frames, joints, 6});
  in.root = torch::randn({batch, frames, 3});
  in.times = (torch::arange(frames, torch::kFloat32) / 60.0).unsqueeze(0).expand({batch, frames}).contiguous();
  in.joint_codes = chain_codes(joints, c.joint_code_dim).unsqueeze(0).expand({batch, -1, -1}).contiguous();
  in.joint_mask = torch::ones({batch, joints}, torch::kBool);
  return in;
}

// Decode at the input's own frames and joints.
inline nn::DecodeQuery query_of(const nn::MotionInput& in) { return nn::DecodeQuery{in.times, in.joint_codes}; }

// Number of scalars in a module's parameters.
inline int64_t parameter_scalars(const torch::nn::Module& m) {
  int64_t n = 0;
  for (const auto& p : m.parameters()) n += p.numel();
  return n;
}

}  // namespace funphase::testing
