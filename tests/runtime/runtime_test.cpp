#include "funphase/runtime/runtime.h"

#include <gtest/gtest.h>

#include <ATen/Parallel.h>

#include "funphase/core/error.h"

using namespace funphase;

TEST(Runtime, ConfigureThreadsUsesAllCoresByDefault) {
  int n = configure_threads(0);
  EXPECT_GE(n, 1);
  EXPECT_EQ(at::get_num_threads(), n);
  EXPECT_EQ(configure_threads(1), 1);
  configure_threads(0);
}

TEST(Runtime, ParseDevice) {
  EXPECT_EQ(parse_device("cpu").type(), c10::kCPU);
  EXPECT_THROW(parse_device("tpu"), Error);
  auto d = parse_device("auto");
  EXPECT_TRUE(d.is_cpu() || d.is_cuda());
}
