// The one place where LibTorch 1.13 (Debian) and 2.x (PyTorch wheels) differ
// for this project. Code elsewhere uses these names instead of #if-ing on the
// version itself.
#pragma once

#include <torch/version.h>

#define FUNPHASE_TORCH_AT_LEAST(major, minor) \
  (TORCH_VERSION_MAJOR > (major) || (TORCH_VERSION_MAJOR == (major) && TORCH_VERSION_MINOR >= (minor)))

namespace funphase::compat {

// A short "major.minor.patch" string of the LibTorch this was built against.
inline const char* torch_version() { return TORCH_VERSION; }

}  // namespace funphase::compat
