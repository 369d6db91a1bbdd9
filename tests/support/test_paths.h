// Helpers for every test suite, the torch-free ones (core, io) included:
// paths to the real data beside the checkout, temporary folders, error
// messages, and whether libtorch was loaded into the process.
#pragma once

#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <mutex>
#include <string>
#include <system_error>
#include <vector>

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

// The temporary folders a test process made, removed when it exits (a
// function-local static of an inline function: one per process, whatever
// the translation unit), so that repeated `make test` runs do not fill /tmp.
// FUNPHASE_KEEP_TEST_DIRS=1 keeps them, to look at what a failing test wrote.
class TempDirs {
 public:
  static TempDirs& instance() {
    static TempDirs dirs;
    return dirs;
  }
  void add(const std::filesystem::path& dir) {
    std::lock_guard<std::mutex> lock(mutex_);  // tests of process groups make folders from threads
    dirs_.push_back(dir);
  }
  ~TempDirs() {
    if (::getpid() != owner_) return;  // a forked child (a death test) leaves its parent's folders alone
    const char* keep = std::getenv("FUNPHASE_KEEP_TEST_DIRS");
    if (keep && std::string(keep) == "1") return;
    for (const auto& dir : dirs_) {
      std::error_code ignored;  // a folder a test removed itself, or one still in use
      std::filesystem::remove_all(dir, ignored);
    }
  }

 private:
  TempDirs() : owner_(::getpid()) {}
  pid_t owner_;
  std::mutex mutex_;
  std::vector<std::filesystem::path> dirs_;
};

// A fresh, empty temporary folder for one test, removed when the test
// process exits (TempDirs).
inline std::filesystem::path temp_dir(const std::string& name) {
  auto dir = std::filesystem::temp_directory_path() /
             ("funphase_test_" + name + "_" + std::to_string(::getpid()));
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  TempDirs::instance().add(dir);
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
