#include "funphase/data/resample.h"

#include <cmath>
#include <string>

#include <torch/torch.h>

#include "funphase/core/error.h"
#include "funphase/motion/rotation.h"

namespace funphase::data {

Clip resample(const Clip& clip, double fps) {
  if (!(fps > 0) || !std::isfinite(fps))
    throw Error("clip '" + clip.name + "': target fps must be positive and finite, got " + std::to_string(fps));
  validate_clip(clip);
  const int64_t frames = clip.num_frames();
  const double ratio = clip.fps / fps;  // original frames per result frame
  // The tolerance keeps 29.97-style ratios from losing the last frame to rounding.
  const int64_t count = static_cast<int64_t>(std::floor((frames - 1) / ratio + 1e-9)) + 1;

  // Source frame index and blend weight of every result frame, computed in
  // double so that result frames on original times snap to them exactly.
  std::vector<int64_t> lower(count), upper(count);
  std::vector<double> weight(count);
  for (int64_t k = 0; k < count; ++k) {
    double u = k * ratio;
    double nearest = std::round(u);
    if (std::abs(u - nearest) < 1e-9) u = nearest;
    int64_t i = std::min<int64_t>(static_cast<int64_t>(std::floor(u)), frames - 1);
    lower[k] = i;
    upper[k] = std::min<int64_t>(i + 1, frames - 1);
    weight[k] = u - static_cast<double>(i);
  }
  torch::Tensor lo = torch::tensor(lower, torch::kLong), hi = torch::tensor(upper, torch::kLong);
  torch::Tensor w = torch::tensor(weight, torch::kFloat64);

  torch::Tensor q = clip.rotations.to(torch::kFloat64);
  torch::Tensor q0 = q.index_select(0, lo), q1 = q.index_select(0, hi);
  torch::Tensor blended = motion::quat_slerp(q0, q1, w.view({count, 1}).expand({count, q.size(1)}));
  // Exact copies where the weight is zero (slerp's own rounding aside).
  torch::Tensor on_frame = (w == 0).view({count, 1, 1});
  blended = torch::where(on_frame, q0, blended);

  torch::Tensor r = clip.root_positions.to(torch::kFloat64);
  torch::Tensor r0 = r.index_select(0, lo), r1 = r.index_select(0, hi);
  torch::Tensor root = r0 + (r1 - r0) * w.view({count, 1});

  Clip out = clip;
  out.fps = fps;
  out.rotations = blended.to(torch::kFloat32).contiguous();
  out.root_positions = root.to(torch::kFloat32).contiguous();
  return out;
}

Clip cut(const Clip& clip, int64_t first, int64_t last) {
  const int64_t frames = clip.num_frames();
  if (first < 0 || last > frames || first >= last)
    throw Error("clip '" + clip.name + "': frame range [" + std::to_string(first) + ", " + std::to_string(last) +
                ") is not inside its " + std::to_string(frames) + " frames (need 0 <= first < last <= " +
                std::to_string(frames) + ")");
  Clip out = clip;
  out.rotations = clip.rotations.narrow(0, first, last - first).contiguous();
  out.root_positions = clip.root_positions.narrow(0, first, last - first).contiguous();
  return out;
}

}  // namespace funphase::data
