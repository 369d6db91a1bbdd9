#include "funphase/core/progress.h"

#include <gtest/gtest.h>

#include <cstdio>
#include <string>

using namespace funphase;

TEST(Progress, FormatsDurations) {
  EXPECT_EQ(Progress::format_duration(0), "0m00s");
  EXPECT_EQ(Progress::format_duration(75), "1m15s");
  EXPECT_EQ(Progress::format_duration(3 * 3600 + 120), "3h02m");
  EXPECT_EQ(Progress::format_duration(-1), "?");
}

TEST(Progress, PlainLinesWhenNotATerminal) {
  std::FILE* f = std::tmpfile();
  ASSERT_NE(f, nullptr);
  {
    Progress p("train", 0, 10, f, 5);
    for (int64_t s = 0; s < 10; ++s) p.update(s, "loss 1.0");
  }
  std::rewind(f);
  std::string text;
  char buf[256];
  while (std::fgets(buf, sizeof buf, f)) text += buf;
  std::fclose(f);
  // First step, every 5th, and the last: steps 1, 5, 10.
  EXPECT_NE(text.find("train step 1/10 loss 1.0 ETA"), std::string::npos);
  EXPECT_NE(text.find("train step 5/10"), std::string::npos);
  EXPECT_NE(text.find("train step 10/10"), std::string::npos);
  EXPECT_EQ(text.find("train step 3/10"), std::string::npos);
  EXPECT_EQ(text.find('\r'), std::string::npos);
}
