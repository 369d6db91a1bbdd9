#include "funphase/runtime/precision.h"

#include <ATen/autocast_mode.h>

#include "funphase/core/error.h"
#include "funphase/runtime/torch_compat.h"

namespace funphase {

Precision parse_precision(const std::string& name) {
  if (name == "fp32") return Precision::Float32;
  if (name == "bf16") return Precision::BFloat16;
  throw Error("precision '" + name + "': expected fp32 or bf16");
}

const char* precision_name(Precision p) { return p == Precision::BFloat16 ? "bf16" : "fp32"; }

AutocastScope::AutocastScope(Precision p, c10::DeviceType device) : device_(device) {
  if (p != Precision::BFloat16) return;
  active_ = true;
  was_enabled_ = compat::autocast_enabled(device_);
  compat::set_autocast(device_, true, at::kBFloat16);
  at::autocast::increment_nesting();
}

AutocastScope::~AutocastScope() {
  if (!active_) return;
  compat::set_autocast(device_, was_enabled_, at::kBFloat16);
  if (at::autocast::decrement_nesting() == 0) at::autocast::clear_cache();
}

}  // namespace funphase
