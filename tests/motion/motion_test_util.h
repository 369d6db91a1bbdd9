// Small helpers the motion tests share (one copy, so the unity build can
// compile several test files as one translation unit).
#pragma once

#include <cmath>
#include <cstdint>
#include <vector>

#include <torch/torch.h>

namespace motion_test {

inline const double kPi = std::acos(-1.0);

// A float64 tensor of `values` with `shape` (row-major).
inline torch::Tensor f64(std::vector<double> values, std::vector<int64_t> shape) {
  return torch::tensor(values, torch::kFloat64).view(shape);
}

}  // namespace motion_test
