#include "funphase/train/schedule.h"

#include <gtest/gtest.h>

using funphase::train::CosineSchedule;

TEST(CosineSchedule, WarmsUpLinearlyThenDecaysToTheFloor) {
  CosineSchedule s{1e-3, 1e-5, 10, 110};
  EXPECT_DOUBLE_EQ(s.at(0), 1e-4);        // 1/10 of the peak
  EXPECT_DOUBLE_EQ(s.at(9), 1e-3);        // peak at the end of warm-up
  EXPECT_DOUBLE_EQ(s.at(10), 1e-3);       // cosine starts at the peak
  EXPECT_NEAR(s.at(60), 0.5 * (1e-3 + 1e-5), 1e-12);  // half-way: the mean
  EXPECT_DOUBLE_EQ(s.at(110), 1e-5);
  EXPECT_DOUBLE_EQ(s.at(500), 1e-5);
  for (int64_t t = 10; t < 110; ++t) EXPECT_GE(s.at(t), s.at(t + 1));
}

TEST(CosineSchedule, NoWarmup) {
  CosineSchedule s{2e-4, 0.0, 0, 100};
  EXPECT_DOUBLE_EQ(s.at(0), 2e-4);
  EXPECT_NEAR(s.at(100), 0.0, 1e-15);
}

TEST(WarmupConstantSchedule, RampsThenHoldsTheRate) {
  funphase::train::WarmupConstantSchedule s{1e-3, 4};
  EXPECT_DOUBLE_EQ(s.at(0), 2.5e-4);
  EXPECT_DOUBLE_EQ(s.at(3), 1e-3);
  EXPECT_DOUBLE_EQ(s.at(4), 1e-3);
  EXPECT_DOUBLE_EQ(s.at(100000), 1e-3);
  EXPECT_DOUBLE_EQ((funphase::train::WarmupConstantSchedule{5e-4, 0}.at(0)), 5e-4);
}
