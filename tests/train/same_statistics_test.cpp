// check_same_statistics: what a resumed diffusion or controller run compares
// (its saved statistics against those recomputed from the clips it is given).
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <string>

#include "funphase/core/error.h"
#include "funphase/train/same_statistics.h"

using funphase::Error;
using funphase::train::check_same_statistics;

namespace {

// The message of the Error check_same_statistics throws, or "" when it passes.
std::string refusal(const torch::Tensor& saved, const torch::Tensor& now) {
  try {
    check_same_statistics("run/stats.json", {{"mean", saved, now}}, "the data changed");
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}

}  // namespace

TEST(SameStatistics, AcceptsTheSameValuesAndFloatingPointNoise) {
  const auto saved = torch::tensor({0.5, -200.0, 3.0});
  EXPECT_EQ(refusal(saved, saved.clone()), "");
  // The tolerance is 1e-4 of the largest magnitude (200): 0.019 passes, in any element.
  EXPECT_EQ(refusal(saved, saved + torch::tensor({0.019, -0.019, 0.019})), "");
  // Below magnitude 1 the scale is 1: 5e-5 passes.
  EXPECT_EQ(refusal(torch::tensor({1e-3f}), torch::tensor({1e-3f + 5e-5f})), "");
}

TEST(SameStatistics, NamesTheFirstElementThatMoved) {
  const auto saved = torch::tensor({0.5, -200.0, 3.0});
  EXPECT_EQ(refusal(saved, torch::tensor({0.5, -200.0, 3.03})),
            "run/stats.json: the data changed (mean[2]: saved 3, now 3.03)");
  EXPECT_EQ(refusal(torch::tensor({1.0}), torch::tensor({1.0 + 2e-4})),
            "run/stats.json: the data changed (mean[0]: saved 1, now 1.0002)");
}

TEST(SameStatistics, RefusesAnotherShapeAndNonFiniteValues) {
  EXPECT_EQ(refusal(torch::zeros({3}), torch::zeros({4})),
            "run/stats.json: the data changed (mean is 4 now, 3 when the run started)");
  EXPECT_EQ(refusal(torch::zeros({2, 4}), torch::zeros({8})),
            "run/stats.json: the data changed (mean is 8 now, 2 x 4 when the run started)");
  const double nan = std::numeric_limits<double>::quiet_NaN();
  EXPECT_NE(refusal(torch::tensor({1.0, 2.0}), torch::tensor({1.0, nan})).find("mean[1]: saved 2, now nan"),
            std::string::npos);
  // Each statistic is checked: the second one's change is found.
  try {
    check_same_statistics("f", {{"mean", torch::ones({2}), torch::ones({2})}, {"std", torch::ones({2}), torch::zeros({2})}},
                          "changed");
    ADD_FAILURE() << "accepted";
  } catch (const Error& e) {
    EXPECT_EQ(std::string(e.what()), "f: changed (std[0]: saved 1, now 0)");
  }
}
