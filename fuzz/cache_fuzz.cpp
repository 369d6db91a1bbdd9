// libFuzzer target: the dataset cache's clip decoder (data/clip_bytes.cpp).
// Any payload must decode to valid clips or be refused with funphase::Error,
// never crash or allocate more than the payload could hold.
#include <cstdint>
#include <cstdlib>

#include "funphase/core/error.h"
#include "funphase/data/cache.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  try {
    const auto clips = funphase::data::decode_clips(reinterpret_cast<const char*>(data), size);
    // What decodes must survive the codec: encoded, decoded and encoded again
    // it gives the same bytes. (Not the input's bytes: labels are a map, so a
    // payload with them out of order is valid and encodes sorted.)
    const std::string once = funphase::data::encode_clips(clips);
    if (funphase::data::encode_clips(funphase::data::decode_clips(once)) != once) std::abort();
  } catch (const funphase::Error&) {
  }
  return 0;
}
