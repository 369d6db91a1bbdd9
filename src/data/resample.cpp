#include "funphase/data/resample.h"

#include <algorithm>
#include <cmath>
#include <iomanip>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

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

namespace {

// Rotations by SLERP and the root linearly between frames (q0, r0) and
// (q1, r1) at weight w ([count], float64, in [0, 1)): q [count, J, 4], r
// [count, 3], float64; exact copies of q0 where the weight is 0 (slerp's own
// rounding aside). Float32 out. One function for resample and
// play_at_speeds, so that both give the same bits.
std::pair<torch::Tensor, torch::Tensor> blend_frames(const torch::Tensor& q0, const torch::Tensor& q1,
                                                     const torch::Tensor& r0, const torch::Tensor& r1,
                                                     const torch::Tensor& w) {
  const int64_t count = w.size(0);
  torch::Tensor blended = motion::quat_slerp(q0, q1, w.view({count, 1}).expand({count, q0.size(1)}));
  torch::Tensor on_frame = (w == 0).view({count, 1, 1});
  blended = torch::where(on_frame, q0, blended);
  torch::Tensor root = r0 + (r1 - r0) * w.view({count, 1});
  return {blended.to(torch::kFloat32).contiguous(), root.to(torch::kFloat32).contiguous()};
}

// A number as the error messages print it: enough digits that a span just
// outside its clip does not read as inside.
std::string exact(double x) {
  std::ostringstream out;
  out << std::setprecision(12) << x;
  return out.str();
}

void check_span(const PlayedSpan& span, size_t index, const PlayedSpan& first) {
  const std::string who = "play_at_speeds: span " + std::to_string(index);
  if (span.clip == nullptr) throw Error(who + " has no clip");
  const Clip& clip = *span.clip;
  const std::string of = who + " of clip '" + clip.name + "'";
  if (span.frames < 1) throw Error(of + ": " + std::to_string(span.frames) + " frames (>= 1 expected)");
  if (span.frames != first.frames)
    throw Error(of + ": " + std::to_string(span.frames) + " frames, span 0 " + std::to_string(first.frames) +
                " (every span needs the same number of frames)");
  if (clip.num_joints() != first.clip->num_joints())
    throw Error(of + ": " + std::to_string(clip.num_joints()) + " joints, span 0's clip '" + first.clip->name +
                "' " + std::to_string(first.clip->num_joints()));
  if (!std::isfinite(span.speed) || span.speed <= 0.0)
    throw Error(of + ": speed " + exact(span.speed) + " must be finite and > 0");
  const double last = static_cast<double>(span.start) + static_cast<double>(span.frames - 1) * span.speed;
  if (span.start < 0 || last > static_cast<double>(clip.num_frames() - 1) + 1e-9)
    throw Error(of + ": frames [" + std::to_string(span.start) + ", " + exact(last) + "] are not inside its " +
                std::to_string(clip.num_frames()) + " frames");
}

}  // namespace

Clip resample(const Clip& clip, double fps) {
  validate_clip(clip);
  const ResampleGrid grid = resample_grid(clip.num_frames(), clip.num_joints(), clip.fps, fps, "clip '" + clip.name + "'");
  torch::Tensor lo = torch::tensor(grid.lower, torch::kLong), hi = torch::tensor(grid.upper, torch::kLong);
  torch::Tensor w = torch::tensor(grid.weight, torch::kFloat64);
  torch::Tensor q = clip.rotations.to(torch::kFloat64), r = clip.root_positions.to(torch::kFloat64);
  auto [rotations, root] = blend_frames(q.index_select(0, lo), q.index_select(0, hi), r.index_select(0, lo),
                                        r.index_select(0, hi), w);
  Clip out = clip;
  out.fps = fps;
  out.rotations = rotations;
  out.root_positions = root;
  return out;
}

PlayedFrames play_at_speeds(const std::vector<PlayedSpan>& spans) {
  if (spans.empty()) throw Error("play_at_speeds: no spans");
  const int64_t n = static_cast<int64_t>(spans.size()), frames = spans.front().frames;
  // Each span's lower frames then its upper ones, gathered from its clip; the
  // grid is resample's for the clip cut at the span (the frames from start
  // to one past the last one needed), so the weights are its to the bit.
  for (size_t i = 0; i < spans.size(); ++i) check_span(spans[i], i, spans.front());
  std::vector<torch::Tensor> rotations, roots;
  std::vector<double> weights;
  weights.reserve(static_cast<size_t>(n * frames));
  for (size_t i = 0; i < spans.size(); ++i) {
    const PlayedSpan& span = spans[i];
    const Clip& clip = *span.clip;
    const double last = static_cast<double>(span.start) + static_cast<double>(frames - 1) * span.speed;
    const int64_t end = std::min<int64_t>(clip.num_frames(), static_cast<int64_t>(std::floor(last)) + 2);
    const ResampleGrid grid = resample_grid(end - span.start, clip.num_joints(), clip.fps, clip.fps / span.speed,
                                            "play_at_speeds: span " + std::to_string(i) + " of clip '" + clip.name + "'");
    if (grid.size() < frames)  // within check_span's 1e-9 clip frames but not the grid's 1e-9 result frames
      throw Error("play_at_speeds: span " + std::to_string(i) + " of clip '" + clip.name + "': " +
                  std::to_string(frames) + " frames at speed " + exact(span.speed) + " from frame " +
                  std::to_string(span.start) + " run past its end");
    std::vector<int64_t> rows(static_cast<size_t>(2 * frames));
    for (int64_t k = 0; k < frames; ++k) {
      rows[static_cast<size_t>(k)] = span.start + grid.lower[static_cast<size_t>(k)];
      rows[static_cast<size_t>(frames + k)] = span.start + grid.upper[static_cast<size_t>(k)];
      weights.push_back(grid.weight[static_cast<size_t>(k)]);
    }
    const torch::Tensor index = torch::tensor(rows, torch::kLong);
    rotations.push_back(clip.rotations.index_select(0, index));
    roots.push_back(clip.root_positions.index_select(0, index));
  }
  const int64_t joints = spans.front().clip->num_joints();
  const torch::Tensor q = torch::stack(rotations).to(torch::kFloat64);  // [n, 2F, J, 4]
  const torch::Tensor r = torch::stack(roots).to(torch::kFloat64);      // [n, 2F, 3]
  const auto lower = [&](const torch::Tensor& t) { return t.narrow(1, 0, frames).flatten(0, 1); };
  const auto upper = [&](const torch::Tensor& t) { return t.narrow(1, frames, frames).flatten(0, 1); };
  auto [rotation, root] =
      blend_frames(lower(q), upper(q), lower(r), upper(r), torch::tensor(weights, torch::kFloat64));
  return {rotation.view({n, frames, joints, 4}), root.view({n, frames, 3})};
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
