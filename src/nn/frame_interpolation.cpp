#include "funphase/nn/frame_interpolation.h"

#include <vector>

#include <torch/torch.h>

namespace funphase::nn {

torch::Tensor interpolate_frames(const torch::Tensor& values, const torch::Tensor& times, const torch::Tensor& at) {
  TORCH_CHECK(values.dim() >= 2 && times.dim() == 2 && times.size(0) == values.size(0) &&
                  times.size(1) == values.size(1) && times.size(1) >= 1 && at.dim() == 1,
              "interpolate_frames: values [B,T,...], times [B,T] (T >= 1) and at [N] expected");
  const int64_t batch = values.size(0), frames = values.size(1), samples = at.size(0);
  torch::Tensor query = at.detach().to(times.dtype()).unsqueeze(0).expand({batch, samples}).contiguous();  // [B,N]
  if (frames == 1) {
    std::vector<int64_t> shape = values.sizes().vec();
    shape[1] = samples;
    return values.expand(shape);
  }
  torch::Tensor sorted = times.detach().contiguous();
  // hi: the first frame at or after the sample, kept within [1, T-1] so that
  // samples outside the frames use the end pair (and are clamped below).
  torch::Tensor hi = torch::searchsorted(sorted, query).clamp(1, frames - 1);  // [B,N]
  torch::Tensor lo = hi - 1;
  torch::Tensor t_lo = sorted.gather(1, lo), t_hi = sorted.gather(1, hi);
  torch::Tensor weight = ((query - t_lo) / (t_hi - t_lo).clamp_min(1e-9)).clamp(0.0, 1.0);  // [B,N]
  // Indices and weights broadcast over the trailing value dimensions.
  std::vector<int64_t> view = {batch, samples};
  for (int64_t d = 2; d < values.dim(); ++d) view.push_back(1);
  std::vector<int64_t> expanded = values.sizes().vec();
  expanded[1] = samples;
  auto pick = [&](const torch::Tensor& index) { return values.gather(1, index.view(view).expand(expanded)); };
  torch::Tensor w = weight.to(values.dtype()).view(view);
  return pick(lo) * (1 - w) + pick(hi) * w;
}

}  // namespace funphase::nn
