// Per-frame values resampled to other times by linear interpolation between
// the two nearest frames in time, held constant before the first frame and
// after the last. What lets the frame reader (config.frame_interpolation)
// see sparse keyframes as a continuous motion, the way SLERP in-betweening
// does, instead of reading every latent sample from its nearest keyframe.
//
//   values [B,T,...] at times [B,T] (seconds, increasing along T per row),
//   at [N] (seconds, any order)  ->  [B,N,...]
//
// Exact for values linear in time between frames; at a frame's own time it
// returns that frame. Gradients flow to `values`, not to the times (they are
// detached). Only time differences enter, so moving every time and every
// `at` by the same Δ changes nothing (the reader's shift-equivariance is
// kept). Times that do not increase are not checked (the callers' frames
// are sorted) and give meaningless weights.
#pragma once

#include <torch/types.h>

namespace funphase::nn {

torch::Tensor interpolate_frames(const torch::Tensor& values, const torch::Tensor& times, const torch::Tensor& at);

}  // namespace funphase::nn
