// libFuzzer target: the model config reader (nn/config.cpp, through
// JsonObjectReader). Any text must give a validated config or a
// funphase::Error naming the problem; nlohmann's own parse errors are the
// JSON layer's (caught, as the CLI's readers do).
#include <cstdint>
#include <string>

#include <nlohmann/json.hpp>

#include "funphase/core/error.h"
#include "fuzz_json.h"
#include "funphase/nn/config.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const auto j = fuzz_json(data, size);
  if (!j) return 0;
  try {
    funphase::nn::FunPhaseConfig config;
    from_json(*j, config);
    config.validate("fuzz.json");
  } catch (const funphase::Error&) {
  }
  return 0;
}
