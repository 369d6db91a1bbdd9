// What the JSON-reading fuzz targets share: the fuzzer's bytes as JSON, or
// nothing (nlohmann's parse errors are the JSON layer's, caught as the CLI's
// readers catch them, not findings).
#pragma once

#include <cstddef>
#include <cstdint>
#include <optional>

#include <nlohmann/json.hpp>

inline std::optional<nlohmann::json> fuzz_json(const uint8_t* data, size_t size) {
  try {
    return nlohmann::json::parse(reinterpret_cast<const char*>(data), reinterpret_cast<const char*>(data) + size);
  } catch (const nlohmann::json::exception&) {
    return std::nullopt;
  }
}
