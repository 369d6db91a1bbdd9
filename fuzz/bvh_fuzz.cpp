// libFuzzer target: the BVH reader. Any input must parse or be refused with a
// funphase::InputError; nothing may crash, hang, read out of bounds or ask for
// more memory than the limits allow. What parses must survive the writer:
// format_bvh's text parses again to the same structure and values.
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <string_view>

#include "funphase/core/error.h"
#include "funphase/io/bvh.h"

namespace {
// Tighter than the defaults, so the fuzzer explores instead of filling memory:
// the limits themselves are checked by the unit tests.
funphase::io::BvhLimits fuzz_limits() {
  funphase::io::BvhLimits limits;
  limits.max_joints = 256;
  limits.max_frames = 100'000;
  limits.max_joint_frames = 1'000'000;
  limits.max_values = 1'000'000;
  return limits;
}

bool same_values(const funphase::io::Bvh& a, const funphase::io::Bvh& b) {
  if (a.values.size() != b.values.size()) return false;
  for (size_t i = 0; i < a.values.size(); ++i) {
    const double x = a.values[i], y = b.values[i];
    if (std::abs(x - y) > 1e-4 * std::max(1.0, std::abs(x))) return false;
  }
  return true;
}
}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace funphase;
  static const io::BvhLimits limits = fuzz_limits();
  io::Bvh bvh;
  try {
    bvh = io::parse_bvh(std::string_view(reinterpret_cast<const char*>(data), size), "fuzz.bvh", limits);
  } catch (const InputError&) {
    return 0;  // refused, as it should be
  }
  const io::Bvh again = io::parse_bvh(io::format_bvh(bvh), "formatted.bvh", limits);
  if (again.joints.size() != bvh.joints.size() || again.num_frames != bvh.num_frames || !same_values(bvh, again))
    std::abort();  // the writer lost something the reader accepted
  return 0;
}
