#include "funphase/core/atomic_file.h"

#include <gtest/gtest.h>

#include <filesystem>

#include "funphase/core/error.h"

namespace fs = std::filesystem;
using namespace funphase;

namespace {
fs::path fresh_dir(const std::string& name) {
  fs::path dir = fs::temp_directory_path() / ("funphase_core_test_" + name + "_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir;
}
}  // namespace

TEST(AtomicFile, WritesAndCreatesParents) {
  fs::path dir = fresh_dir("writes");
  fs::path target = dir / "a" / "b" / "out.txt";
  write_text_atomically(target, "hello\n");
  EXPECT_EQ(read_file(target), "hello\n");
  fs::remove_all(dir);
}

TEST(AtomicFile, FailedWriteKeepsPreviousContentAndLeavesNoTemporary) {
  fs::path dir = fresh_dir("keeps");
  fs::path target = dir / "ckpt.bin";
  write_text_atomically(target, "old");
  EXPECT_THROW(write_file_atomically(target, [](std::ostream& out) {
                 out << "partial";
                 throw Error("simulated failure");
               }),
               Error);
  EXPECT_EQ(read_file(target), "old");
  int files = 0;
  for (auto& e : fs::directory_iterator(dir)) { (void)e; ++files; }
  EXPECT_EQ(files, 1);
  fs::remove_all(dir);
}

TEST(AtomicFile, ReadMissingFileNamesIt) {
  try {
    read_file("/nonexistent/funphase/file.bvh");
    FAIL() << "expected an error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent/funphase/file.bvh"), std::string::npos);
  }
}

TEST(InputErrorFormat, NamesFileLineAndProblem) {
  InputError e("walk.bvh", 12, "expected a number");
  EXPECT_STREQ(e.what(), "walk.bvh:12: expected a number");
  InputError no_line("walk.bvh", 0, "empty file");
  EXPECT_STREQ(no_line.what(), "walk.bvh: empty file");
}
