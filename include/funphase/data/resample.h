// Changing a clip's frame rate and cutting frame ranges.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "funphase/data/clip.h"

namespace funphase::data {

// Longest result a resampling may produce (frames): 10 hours at 240 fps. A
// corrupt Frame Time or target rate would otherwise ask for terabytes.
inline constexpr int64_t kMaxResampledFrames = 8'640'000;
// Longest result in frames × joints: the BVH reader's default cap on what a
// file may hold (io::BvhLimits::max_joint_frames), so resampling cannot turn
// a file that passed it into one that would not have.
inline constexpr int64_t kMaxResampledJointFrames = 20'000'000;

// Where each frame of a resampled sequence falls in the original: result frame
// k lies between original frames lower[k] and upper[k] (= lower[k] + 1, or the
// last frame) at fraction weight[k] in [0, 1); weight 0 exactly when it falls on
// an original frame (within 1e-9 frames). `frames` >= 1 at `from_fps` become
// floor((frames - 1) * to_fps / from_fps) + 1 frames at `to_fps`. Throws
// funphase::Error naming `what` for a rate that is not positive and finite, or a
// result longer than `max_frames` or, for a skeleton of `joints` joints (>= 1),
// than `max_joint_frames` frames × joints, before allocating anything.
struct ResampleGrid {
  std::vector<int64_t> lower, upper;
  std::vector<double> weight;
  int64_t size() const { return static_cast<int64_t>(weight.size()); }
};
ResampleGrid resample_grid(int64_t frames, int64_t joints, double from_fps, double to_fps, const std::string& what,
                           int64_t max_frames = kMaxResampledFrames,
                           int64_t max_joint_frames = kMaxResampledJointFrames);

// The clip sampled at `fps` (> 0, finite) over the same time span: frame k of
// the result is at time k / fps, for every k with k / fps <= (T - 1) / clip.fps
// (so 30 -> 60 fps turns T frames into 2T - 1). Rotations are interpolated by
// quaternion SLERP (shortest arc), the root position linearly; a result frame
// that falls on an original frame time (within 1e-9 frames) copies that frame
// exactly, so resampling to the clip's own fps returns it unchanged and
// 30 -> 60 -> 30 returns the original. Throws funphase::Error for a bad fps or
// a result over kMaxResampledFrames frames or kMaxResampledJointFrames
// frames × joints.
Clip resample(const Clip& clip, double fps);

// A stretch of a clip played at another speed: `frames` (>= 1) frames from
// clip frame `start` (>= 0), `speed` (finite, > 0) clip frames apart, the last
// of them at start + (frames - 1) * speed <= the clip's last frame (within
// 1e-9 frames, of the clip and of the result: resample_grid's tolerance). The
// clip is borrowed and must outlive the call.
struct PlayedSpan {
  const Clip* clip = nullptr;
  int64_t start = 0;
  int64_t frames = 0;
  double speed = 1.0;
};

// Every span's frames, to the bit what resample (SLERP, linear root) gives for
// the clip cut at the span and resampled to clip.fps / speed, first `frames`
// of it: rotations [n, frames, J, 4], root_positions [n, frames, 3], float32,
// row i for spans[i], in new memory (no view of a clip). Computed together,
// one interpolation for all n spans, since a training batch re-times most of
// its windows (speed augmentation). The spans share one joint count J and one
// `frames`; their clips passed validate_clip (this does not check their values
// again). Throws funphase::Error, naming the span's index and clip, for no
// spans, a span without a clip, frames < 1 or unlike the first span's, a
// joint count unlike the first clip's, a speed that is not finite and > 0, a
// span outside its clip, and a result over resample_grid's limits.
struct PlayedFrames {
  torch::Tensor rotations, root_positions;
};
PlayedFrames play_at_speeds(const std::vector<PlayedSpan>& spans);

// Frames [first, last) of the clip (last exclusive), 0 <= first < last <= T.
// Throws funphase::Error naming the clip and the range otherwise.
Clip cut(const Clip& clip, int64_t first, int64_t last);

}  // namespace funphase::data
