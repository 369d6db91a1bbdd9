#include "funphase/train/same_statistics.h"

#include <algorithm>

#include "funphase/core/error.h"
#include "funphase/core/text.h"

namespace funphase::train {

namespace {

std::string shape_text(const torch::Tensor& t) {
  std::string out;
  for (int64_t size : t.sizes()) out += (out.empty() ? "" : " x ") + std::to_string(size);
  return out.empty() ? "a scalar" : out;
}

}  // namespace

void check_same_statistics(const std::string& where, const std::vector<SavedStatistic>& statistics,
                           const std::string& advice) {
  for (const SavedStatistic& s : statistics) {
    if (!s.saved.sizes().equals(s.now.sizes())) {
      throw Error(where + ": " + advice + " (" + s.name + " is " + shape_text(s.now) + " now, " + shape_text(s.saved) +
                  " when the run started)");
    }
    if (s.saved.numel() == 0) continue;
    const auto saved = s.saved.to(torch::kCPU, torch::kFloat64).reshape({-1});
    const auto now = s.now.to(torch::kCPU, torch::kFloat64).reshape({-1});
    const double scale = std::max(1.0, saved.abs().max().item<double>());
    const auto moved = (now - saved).abs();
    // NaN compares false everywhere: a non-finite value counts as moved.
    const auto bad = torch::logical_not(moved <= kStatisticTolerance * scale);
    if (!bad.any().item<bool>()) continue;
    const int64_t i = bad.nonzero().index({0, 0}).item<int64_t>();
    throw Error(where + ": " + advice + " (" + s.name + "[" + std::to_string(i) + "]: saved " +
                format_text("%.6g", saved[i].item<double>()) + ", now " + format_text("%.6g", now[i].item<double>()) + ")");
  }
}

}  // namespace funphase::train
