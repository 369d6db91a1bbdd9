// Helpers for every test suite, the torch-free ones (core, io) included:
// paths to the real data beside the checkout, temporary folders, error
// messages, and whether libtorch was loaded into the process.
#pragma once

#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <string>

#include <gtest/gtest.h>

#include "funphase/core/error.h"

namespace funphase::testing {

// ../shared/data (or FUNPHASE_SHARED_DATA from the environment).
inline std::filesystem::path shared_data() {
  if (const char* env = std::getenv("FUNPHASE_SHARED_DATA")) return env;
#ifdef FUNPHASE_SHARED_DATA
  return FUNPHASE_SHARED_DATA;
#else
  return "../shared/data";
#endif
}

// A fresh, empty temporary folder for one test.
inline std::filesystem::path temp_dir(const std::string& name) {
  auto dir = std::filesystem::temp_directory_path() /
             ("funphase_test_" + name + "_" + std::to_string(::getpid()));
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  return dir;
}

// The message of the funphase::Error `f` throws ("" when it throws none).
inline std::string error_message(const std::function<void()>& f) {
  try {
    f();
  } catch (const funphase::Error& e) {
    return e.what();
  }
  return "";
}

// Whether a shared library whose file name starts with `prefix` (e.g.
// "libtorch", "libc10") is mapped into this process (/proc/self/maps).
inline bool library_loaded(const std::string& prefix) {
  std::ifstream maps("/proc/self/maps");
  std::string line;
  while (std::getline(maps, line)) {
    const auto slash = line.rfind('/');
    if (slash != std::string::npos && line.compare(slash + 1, prefix.size(), prefix) == 0) return true;
  }
  return false;
}

}  // namespace funphase::testing
