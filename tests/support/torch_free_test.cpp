// Compiled into the test binaries of the torch-free base (core, io): they
// link nothing of LibTorch, so a BVH tool or a config checker built on these
// modules starts without loading it.
#include <gtest/gtest.h>

#include "support/test_paths.h"

TEST(TorchFree, StartsWithoutLibtorch) {
  EXPECT_FALSE(funphase::testing::library_loaded("libtorch"));
  EXPECT_FALSE(funphase::testing::library_loaded("libc10"));
  // The probe itself works: the C library is always mapped.
  EXPECT_TRUE(funphase::testing::library_loaded("libc.so") || funphase::testing::library_loaded("libc-"));
}
