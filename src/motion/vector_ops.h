// Small broadcasting helpers on the last axis of 3-vectors, private to the
// motion module. torch::cross needs equal shapes and a dim argument whose
// default changed between LibTorch versions; these do not.
#pragma once

#include <torch/torch.h>

namespace funphase::motion::detail {

// a, b [..., 3] (broadcasting) -> a x b [..., 3].
inline torch::Tensor cross3(const torch::Tensor& a, const torch::Tensor& b) {
  auto a_xyz = a.unbind(-1);
  auto b_xyz = b.unbind(-1);
  return torch::stack({a_xyz[1] * b_xyz[2] - a_xyz[2] * b_xyz[1],
                       a_xyz[2] * b_xyz[0] - a_xyz[0] * b_xyz[2],
                       a_xyz[0] * b_xyz[1] - a_xyz[1] * b_xyz[0]},
                      -1);
}

// Sum over the last axis keeping it: [..., n] -> [..., 1].
inline torch::Tensor dot_keep(const torch::Tensor& a, const torch::Tensor& b) {
  return (a * b).sum(-1, /*keepdim=*/true);
}

// Rows of 3 tensors of shape [...] -> [..., 3, 3] with rows r0, r1, r2.
inline torch::Tensor matrix_from_entries(const torch::Tensor& m00, const torch::Tensor& m01,
                                         const torch::Tensor& m02, const torch::Tensor& m10,
                                         const torch::Tensor& m11, const torch::Tensor& m12,
                                         const torch::Tensor& m20, const torch::Tensor& m21,
                                         const torch::Tensor& m22) {
  auto shape = m00.sizes().vec();
  shape.push_back(3);
  shape.push_back(3);
  return torch::stack({m00, m01, m02, m10, m11, m12, m20, m21, m22}, -1).view(shape);
}

}  // namespace funphase::motion::detail
