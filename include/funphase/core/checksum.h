// A fast 64-bit checksum of bytes (FNV-1a over 64-bit words, then the tail
// bytes): catches flipped or shifted bytes in tens of megabytes. Used for the
// dataset cache's payload and key, and for run fingerprints. Not
// cryptographic: it detects accidents, not tampering.
#pragma once

#include <cstddef>
#include <cstdint>
#include <cstring>

namespace funphase {

inline uint64_t checksum(const char* data, size_t size, uint64_t h = 1469598103934665603ull) {
  const uint64_t prime = 1099511628211ull;
  size_t i = 0;
  for (; i + 8 <= size; i += 8) {
    uint64_t word;
    std::memcpy(&word, data + i, 8);
    h = (h ^ word) * prime;
  }
  for (; i < size; ++i) h = (h ^ static_cast<unsigned char>(data[i])) * prime;
  return h;
}

}  // namespace funphase
