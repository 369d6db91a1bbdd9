#include "funphase/nn/time_encoding.h"

#include <cmath>
#include <string>

#include <torch/torch.h>

#include "funphase/core/error.h"

namespace funphase::nn {

FourierTimeEncoding::FourierTimeEncoding(int64_t frequencies, double min_freq, double max_freq) {
  if (frequencies < 1) throw Error("FourierTimeEncoding: frequencies must be >= 1, got " + std::to_string(frequencies));
  if (!(min_freq > 0.0) || !(max_freq >= min_freq) || !std::isfinite(max_freq)) {
    throw Error("FourierTimeEncoding: need 0 < min_freq <= max_freq, got " + std::to_string(min_freq) + ", " +
                std::to_string(max_freq));
  }
  frequencies_ = torch::empty({frequencies}, torch::kFloat64);
  auto acc = frequencies_.accessor<double, 1>();
  const double ratio = max_freq / min_freq;
  for (int64_t k = 0; k < frequencies; ++k) {
    const double fraction = frequencies == 1 ? 0.0 : static_cast<double>(k) / static_cast<double>(frequencies - 1);
    acc[k] = min_freq * std::pow(ratio, fraction);
  }
}

torch::Tensor FourierTimeEncoding::operator()(const torch::Tensor& times) const {
  TORCH_CHECK(times.is_floating_point(), "FourierTimeEncoding: times must be floating point");
  // The angle is formed in the times' dtype; float32 keeps ~1e-6 relative
  // accuracy for windows of a few seconds, which is all the model needs.
  torch::Tensor freqs = (2.0 * M_PI * frequencies_).to(times.options());
  torch::Tensor angle = times.unsqueeze(-1) * freqs;                 // [..., K]
  torch::Tensor pair = torch::stack({angle.sin(), angle.cos()}, -1);  // [..., K, 2]
  return pair.flatten(-2);                                            // [..., 2K] interleaved
}

}  // namespace funphase::nn
