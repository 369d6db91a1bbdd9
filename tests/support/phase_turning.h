// How fast one phase channel turns along a clip, for the synthetic-gait
// known answers (tests/train/*_phase_test.cpp): shift [T] (cycles) and
// amplitude [T] per frame at `fps`, over the middle half of the frames
// (edge windows repeat edge frames). hz: least-squares slope of the
// unwrapped shift (every step taken as the nearest turn), absolute;
// radius_cv: std / mean of the amplitude (0 for a circle).
#pragma once

#include <cmath>
#include <cstdint>
#include <vector>

#include <torch/torch.h>

namespace funphase::testing {

struct Turning {
  double hz = 0.0;
  double radius_cv = 0.0;
};

// The middle half of a per-frame series [T, ...] as float64: the frames every
// measure here is taken over.
inline torch::Tensor middle_half(const torch::Tensor& per_frame) {
  const int64_t T = per_frame.size(0);
  return per_frame.slice(0, T / 4, T - T / 4).to(torch::kFloat64);
}

inline Turning phase_turning(const torch::Tensor& shift_cycles, const torch::Tensor& amplitude, double fps) {
  auto shift = middle_half(shift_cycles);
  std::vector<double> phase{shift[0].item<double>()};
  for (int64_t t = 1; t < shift.size(0); ++t) {
    double d = shift[t].item<double>() - shift[t - 1].item<double>();
    phase.push_back(phase.back() + d - std::round(d));
  }
  const auto n = static_cast<double>(phase.size());
  double mt = 0, mp = 0;
  for (size_t i = 0; i < phase.size(); ++i) {
    mt += static_cast<double>(i) / fps / n;
    mp += phase[i] / n;
  }
  double sxy = 0, sxx = 0;
  for (size_t i = 0; i < phase.size(); ++i) {
    const double x = static_cast<double>(i) / fps - mt;
    sxy += x * (phase[i] - mp);
    sxx += x * x;
  }
  auto a = middle_half(amplitude);
  return {std::abs(sxy / sxx), (a.std(/*unbiased=*/false) / a.mean()).item<double>()};
}

}  // namespace funphase::testing
