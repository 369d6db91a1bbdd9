// Fourier features of time (paper supp. 7.1 (i)):
//   p(t) = [sin(2 pi f_1 t), cos(2 pi f_1 t), ..., sin(2 pi f_K t), cos(2 pi f_K t)]
// (interleaved per frequency, as the paper writes it) with f_k geometrically
// spaced from min_freq to max_freq (Hz; both ends included, K = 1 gives
// min_freq alone). Times are seconds. No learned weights: the encoding is a
// function of the three numbers, so it needs no storage in a checkpoint.
#pragma once

#include <cstdint>

#include <torch/types.h>

namespace funphase::nn {

class FourierTimeEncoding {
 public:
  // Throws funphase::Error unless frequencies >= 1 and 0 < min_freq <= max_freq.
  FourierTimeEncoding(int64_t frequencies, double min_freq, double max_freq);

  // times [...] seconds (any floating dtype and device) -> [..., 2K] in the
  // same dtype and device.
  torch::Tensor operator()(const torch::Tensor& times) const;

  int64_t dim() const { return 2 * frequencies_.size(0); }
  // [K] float64 on the CPU, Hz.
  const torch::Tensor& frequencies() const { return frequencies_; }

 private:
  torch::Tensor frequencies_;
};

}  // namespace funphase::nn
