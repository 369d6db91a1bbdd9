// The one place where LibTorch 1.13 (Debian) and 2.x (PyTorch wheels) differ
// for this project. Code elsewhere uses these names instead of #if-ing on the
// version itself.
#pragma once

#include <ATen/autocast_mode.h>
#include <c10/core/DeviceType.h>
#include <c10/core/ScalarType.h>
#include <torch/version.h>

#define FUNPHASE_TORCH_AT_LEAST(major, minor) \
  (TORCH_VERSION_MAJOR > (major) || (TORCH_VERSION_MAJOR == (major) && TORCH_VERSION_MINOR >= (minor)))

namespace funphase::compat {

// A short "major.minor.patch" string of the LibTorch this was built against.
inline const char* torch_version() { return TORCH_VERSION; }

// Autocast on one device type: 1.13 has a function per device (cpu / gpu),
// 2.4 and later take the device type (and deprecate the old ones).
inline bool autocast_enabled(c10::DeviceType device) {
#if FUNPHASE_TORCH_AT_LEAST(2, 4)
  return at::autocast::is_autocast_enabled(device);
#else
  return device == c10::DeviceType::CUDA ? at::autocast::is_enabled() : at::autocast::is_cpu_enabled();
#endif
}

inline void set_autocast(c10::DeviceType device, bool enabled, at::ScalarType dtype) {
#if FUNPHASE_TORCH_AT_LEAST(2, 4)
  at::autocast::set_autocast_dtype(device, dtype);
  at::autocast::set_autocast_enabled(device, enabled);
#else
  if (device == c10::DeviceType::CUDA) {
    at::autocast::set_autocast_gpu_dtype(dtype);
    at::autocast::set_enabled(enabled);
  } else {
    at::autocast::set_autocast_cpu_dtype(dtype);
    at::autocast::set_cpu_enabled(enabled);
  }
#endif
}

}  // namespace funphase::compat
