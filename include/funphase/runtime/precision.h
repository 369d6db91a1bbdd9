// Mixed precision: LibTorch's autocast, which runs matrix products (linear,
// matmul, bmm, convolutions) in bfloat16 and keeps the weights, the
// reductions and everything it does not list in float32. On CPUs with AMX or
// AVX512-BF16 (the dev machine has both) oneDNN's bf16 products are several
// times faster than float32 ones; on CUDA it is the GPU's autocast.
// Training uses it for the model's forward pass only; losses, forward
// kinematics, backward and the optimizer stay in float32 (docs/training.md
// measures what it costs in accuracy).
#pragma once

#include <string>

#include <c10/core/DeviceType.h>

namespace funphase {

enum class Precision { Float32, BFloat16 };

// "fp32" or "bf16"; funphase::Error for anything else.
Precision parse_precision(const std::string& name);
const char* precision_name(Precision p);

// Autocast on `device` for the scope's lifetime when `p` is BFloat16 (does
// nothing for Float32). Scopes nest; leaving the outermost one drops the
// bf16 copies of the weights autocast cached, which the next optimizer step
// would make stale.
class AutocastScope {
 public:
  AutocastScope(Precision p, c10::DeviceType device);
  ~AutocastScope();
  AutocastScope(const AutocastScope&) = delete;
  AutocastScope& operator=(const AutocastScope&) = delete;

 private:
  c10::DeviceType device_;
  bool active_ = false;
  bool was_enabled_ = false;
};

}  // namespace funphase
