// libFuzzer target: the model config reader (nn/config.cpp, through
// JsonObjectReader). Any text must give a validated config or a
// funphase::Error naming the problem; nlohmann's own parse errors are the
// JSON layer's (caught, as the CLI's readers do).
#include <cstdint>
#include <string>

#include <nlohmann/json.hpp>

#include "funphase/core/error.h"
#include "funphase/nn/config.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(reinterpret_cast<const char*>(data), reinterpret_cast<const char*>(data) + size);
  } catch (const nlohmann::json::exception&) {
    return 0;
  }
  try {
    funphase::nn::FunPhaseConfig config;
    from_json(j, config);
    config.validate("fuzz.json");
  } catch (const funphase::Error&) {
  }
  return 0;
}
