// libFuzzer target: the phases file reader (train/phases_json.cpp), what
// `funphase decode` reads from a file a user may have downloaded. Any text
// must give a code or a funphase::Error naming the file; what reads must
// write and read again to the same code.
#include <cstdint>
#include <cstdlib>
#include <string>

#include <nlohmann/json.hpp>
#include <torch/torch.h>

#include "funphase/core/error.h"
#include "fuzz_json.h"
#include "funphase/train/clip_codec.h"

namespace {

bool same(const funphase::train::ClipCode& a, const funphase::train::ClipCode& b) {
  if (a.fps != b.fps || a.frames != b.frames || a.window_frames != b.window_frames || a.skeleton != b.skeleton ||
      a.windows.size() != b.windows.size())
    return false;
  for (size_t w = 0; w < a.windows.size(); ++w) {
    const auto &x = a.windows[w], &y = b.windows[w];
    if (x.start_frame != y.start_frame || x.yaw != y.yaw || x.origin_x != y.origin_x || x.origin_z != y.origin_z ||
        !torch::equal(x.shift, y.shift) || !torch::equal(x.amplitude, y.amplitude) ||
        !torch::equal(x.frequency, y.frequency) || !torch::equal(x.offset, y.offset))
      return false;
  }
  return true;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const auto j = fuzz_json(data, size);
  if (!j) return 0;
  funphase::train::ClipCode code;
  try {
    code = funphase::train::clip_code_from_json(*j, "fuzz.json");
  } catch (const funphase::Error&) {
    return 0;
  }
  // Written as float32 and read back: the second reading must be the first.
  const auto again = funphase::train::clip_code_from_json(funphase::train::clip_code_to_json(code, {}), "again.json");
  if (!same(code, again)) std::abort();
  return 0;
}
