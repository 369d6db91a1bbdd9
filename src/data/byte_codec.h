// Little helpers to write and read plain values into a byte string, for the
// clip cache. The reader checks every length against what is left, so a
// truncated or corrupt payload throws instead of reading past the end.
#pragma once

#include <cstdint>
#include <cstring>
#include <string>
#include <type_traits>

#include "funphase/core/checksum.h"
#include "funphase/core/error.h"

namespace funphase::data::codec {

class ByteWriter {
 public:
  template <typename T>
  void put(T value) {
    static_assert(std::is_trivially_copyable_v<T>);
    bytes_.append(reinterpret_cast<const char*>(&value), sizeof(T));
  }
  void put_string(const std::string& s) {
    put<uint64_t>(s.size());
    bytes_.append(s);
  }
  void put_raw(const void* data, size_t size) { bytes_.append(static_cast<const char*>(data), size); }
  std::string& bytes() { return bytes_; }

 private:
  std::string bytes_;
};

class ByteReader {
 public:
  ByteReader(const char* data, size_t size) : data_(data), size_(size) {}
  template <typename T>
  T get() {
    static_assert(std::is_trivially_copyable_v<T>);
    T value;
    std::memcpy(&value, take(sizeof(T)), sizeof(T));
    return value;
  }
  std::string get_string() {
    uint64_t n = get<uint64_t>();
    return std::string(take(n), n);
  }
  const char* take(uint64_t n) {
    if (n > size_ - pos_) throw Error("payload ends early (needs " + std::to_string(n) + " more bytes)");
    const char* at = data_ + pos_;
    pos_ += n;
    return at;
  }
  bool done() const { return pos_ == size_; }
  uint64_t remaining() const { return size_ - pos_; }

 private:
  const char* data_;
  size_t size_;
  size_t pos_ = 0;
};

// The payload checksum (core/checksum.h).
using funphase::checksum;

}  // namespace funphase::data::codec
