// The partial-motion contexts the latent diffusion model learns to complete
// (paper §5.2: generation from a prefix, from keyframes, from part of the
// body). Each training step draws one kind and cuts the autoencoder's input
// down to it; the model is then conditioned on the encoding of what is left.
#pragma once

#include <cstdint>
#include <random>

#include <torch/types.h>

#include "funphase/nn/funphase_model.h"

namespace funphase::diffusion {

enum class ContextKind { Prefix = 0, Keyframes = 1, Joints = 2 };

// "prefix", "keyframes", "joints": the log's name of each kind.
const char* context_kind_name(ContextKind kind);

// Draws a kind uniformly from `rng` and cuts `input` (a batch of windows of
// W >= 2 frames, every skeleton with at least `min_joints` >= 1 joints) down
// to it, in place:
// - Prefix: the first L frames, L uniform in [min(max(2, W/4), W-1), W-1];
//   rot6d, root and times cut alike.
// - Keyframes: every `every`-th frame from a random phase, plus the last
//   frame W-1; `every` uniform in [2, max(2, W/3)].
// - Joints: K of the first `min_joints` joints (ascending, distinct), K the
//   rounded share 0.2-0.8 of min_joints, at least 1; rot6d, joint_codes and
//   joint_mask cut alike, root and times kept.
// Returns the kind drawn. Index tensors are made on `device`.
ContextKind reduce_to_context(nn::MotionInput& input, std::mt19937_64& rng, int64_t W, int64_t min_joints,
                              torch::Device device);

}  // namespace funphase::diffusion
