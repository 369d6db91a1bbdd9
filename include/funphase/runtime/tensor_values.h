// Tensor values as a flat std::vector<double>, for JSON output and metrics.
#pragma once

#include <vector>

#include <ATen/core/Tensor.h>

namespace funphase {

// Every value of `t` (any shape, device or floating/integer dtype) in
// row-major order, converted to double. Copies; `t` is not changed.
inline std::vector<double> to_doubles(const at::Tensor& t) {
  at::Tensor c = t.to(at::kDouble).contiguous().cpu();
  return std::vector<double>(c.data_ptr<double>(), c.data_ptr<double>() + c.numel());
}

}  // namespace funphase
