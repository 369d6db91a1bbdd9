#include "funphase/data/resample.h"

#include <algorithm>
#include <cmath>
#include <string>

#include <torch/torch.h>

#include "funphase/core/error.h"
#include "funphase/motion/rotation.h"

namespace funphase::data {

ResampleGrid resample_grid(int64_t frames, int64_t joints, double from_fps, double to_fps, const std::string& what,
                           int64_t max_frames, int64_t max_joint_frames) {
  if (!(to_fps > 0) || !std::isfinite(to_fps))
    throw Error(what + ": target fps must be positive and finite, got " + std::to_string(to_fps));
  if (!(from_fps > 0) || !std::isfinite(from_fps))
    throw Error(what + ": source fps must be positive and finite, got " + std::to_string(from_fps));
  if (frames < 1) throw Error(what + ": nothing to resample (no frames)");
  const double ratio = from_fps / to_fps;  // original frames per result frame
  // Checked in double first: a huge ratio's quotient does not fit an int64.
  // The tolerance keeps 29.97-style ratios from losing the last frame to rounding.
  const double span = std::floor((frames - 1) / ratio + 1e-9);
  if (!(span < static_cast<double>(max_frames)))
    throw Error(what + ": resampling " + std::to_string(frames) + " frames from " + std::to_string(from_fps) +
                " to " + std::to_string(to_fps) + " fps gives " + std::to_string(span + 1) +
                " frames, over the limit of " + std::to_string(max_frames));
  const double joint_count = static_cast<double>(std::max<int64_t>(joints, 1));
  if (!((span + 1) * joint_count <= static_cast<double>(max_joint_frames)))
    throw Error(what + ": resampling " + std::to_string(frames) + " frames of " + std::to_string(joints) +
                " joints from " + std::to_string(from_fps) + " to " + std::to_string(to_fps) + " fps gives " +
                std::to_string(static_cast<int64_t>(span) + 1) + " frames x " + std::to_string(joints) +
                " joints, over the limit of " + std::to_string(max_joint_frames) + " joint-frames");
  const int64_t count = static_cast<int64_t>(span) + 1;

  // Source frame index and blend weight of every result frame, computed in
  // double so that result frames on original times snap to them exactly.
  ResampleGrid grid;
  grid.lower.resize(count);
  grid.upper.resize(count);
  grid.weight.resize(count);
  for (int64_t k = 0; k < count; ++k) {
    double u = k * ratio;
    double nearest = std::round(u);
    if (std::abs(u - nearest) < 1e-9) u = nearest;
    int64_t i = std::min<int64_t>(static_cast<int64_t>(std::floor(u)), frames - 1);
    grid.lower[k] = i;
    grid.upper[k] = std::min<int64_t>(i + 1, frames - 1);
    grid.weight[k] = std::max(0.0, u - static_cast<double>(i));
  }
  return grid;
}

Clip resample(const Clip& clip, double fps) {
  validate_clip(clip);
  const ResampleGrid grid = resample_grid(clip.num_frames(), clip.num_joints(), clip.fps, fps, "clip '" + clip.name + "'");
  const int64_t count = grid.size();
  const auto& lower = grid.lower;
  const auto& upper = grid.upper;
  const auto& weight = grid.weight;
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
