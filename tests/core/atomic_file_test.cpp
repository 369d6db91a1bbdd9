#include "funphase/core/atomic_file.h"

#include <gtest/gtest.h>

#include <sys/resource.h>
#include <unistd.h>

#include <csignal>
#include <filesystem>
#include <string>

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

int count_files(const fs::path& dir) {
  int files = 0;
  for (auto& e : fs::directory_iterator(dir)) { (void)e; ++files; }
  return files;
}

// A file-size limit for this process while it lives: writes past `bytes`
// fail with EFBIG (SIGXFSZ ignored), as on a full disk.
class FileSizeLimit {
 public:
  explicit FileSizeLimit(rlim_t bytes) {
    old_handler_ = std::signal(SIGXFSZ, SIG_IGN);
    getrlimit(RLIMIT_FSIZE, &old_);
    rlimit lower = old_;
    lower.rlim_cur = bytes;
    setrlimit(RLIMIT_FSIZE, &lower);
  }
  ~FileSizeLimit() {
    setrlimit(RLIMIT_FSIZE, &old_);
    std::signal(SIGXFSZ, old_handler_);
  }

 private:
  rlimit old_{};
  void (*old_handler_)(int) = nullptr;
};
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

TEST(AtomicFile, AFullDiskIsAnErrorAndKeepsThePreviousFile) {
  fs::path dir = fresh_dir("full");
  fs::path target = dir / "checkpoint.pt";
  write_text_atomically(target, "the good checkpoint");
  {
    FileSizeLimit limit(4096);
    const std::string big(1 << 20, 'x');
    try {
      write_text_atomically(target, big);
      ADD_FAILURE() << "a write past the file-size limit must fail";
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find(target.string()), std::string::npos) << e.what();
    }
  }
  EXPECT_EQ(read_file(target), "the good checkpoint");
  EXPECT_EQ(count_files(dir), 1);
  fs::remove_all(dir);
}

TEST(AtomicFile, AFailedVerificationKeepsThePreviousFile) {
  fs::path dir = fresh_dir("verify");
  fs::path target = dir / "out.txt";
  write_text_atomically(target, "old");
  fs::path seen;
  EXPECT_THROW(write_file_atomically(
                   target, [](std::ostream& out) { out << "new"; },
                   [&](const fs::path& tmp) {
                     seen = tmp;
                     EXPECT_EQ(read_file(tmp), "new");  // verify sees the whole new content
                     throw Error("does not read back");
                   }),
               Error);
  EXPECT_EQ(seen.parent_path(), dir);
  EXPECT_EQ(read_file(target), "old");
  EXPECT_EQ(count_files(dir), 1);
  fs::remove_all(dir);
}

TEST(AtomicFile, ABareNameIsWrittenInTheCurrentFolder) {
  fs::path dir = fresh_dir("bare");
  const fs::path before = fs::current_path();
  fs::current_path(dir);
  write_text_atomically("bare.txt", "here");
  fs::current_path(before);
  EXPECT_EQ(read_file(dir / "bare.txt"), "here");
  EXPECT_EQ(count_files(dir), 1);
  fs::remove_all(dir);
}

TEST(AtomicFile, ReadRefusesFilesOverItsLimit) {
  fs::path dir = fresh_dir("cap");
  write_text_atomically(dir / "big.txt", std::string(100, 'a'));
  EXPECT_EQ(read_file(dir / "big.txt", 100).size(), 100u);
  try {
    read_file(dir / "big.txt", 99);
    FAIL() << "expected an error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("100 bytes is over the limit of 99 bytes"), std::string::npos) << e.what();
  }
  // What has no size to ask (a character device, a pipe) is bounded while
  // it is read: /dev/zero never ends.
  try {
    read_file("/dev/zero", 1000);
    FAIL() << "expected an error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("/dev/zero: over the limit of 1000 bytes"), std::string::npos) << e.what();
  }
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
