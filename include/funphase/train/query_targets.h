// The decoder query times of a training step and the ground truth at them.
//
// The decoder is a function of continuous time, but a model queried only at
// a window's frames is free to do anything between them (measured: ACL 257
// m/s² against 6 for real motion when a 30 fps model was decoded at 60 fps).
// Continuous queries are drawn uniformly over the window's span, and the
// truth at a time k + w frames (0 <= w <= 1) is interpolated: local
// rotations by SLERP of frames k and k+1, the root linearly, and global
// positions by forward kinematics of those two (linear interpolation of
// positions would shorten the bones).
#pragma once

#include <cstdint>
#include <random>
#include <vector>

#include <torch/types.h>

#include "funphase/data/batch.h"
#include "funphase/motion/skeleton.h"

namespace funphase::train {

// Q query times of a window of T frames, as frame positions lower + weight,
// sorted ascending, shared by every window of a batch.
struct QueryFrames {
  torch::Tensor lower;   // [Q] int64 in [0, T-1]
  torch::Tensor weight;  // [Q] float32 in [0, 1]; 0 = exactly on frame `lower`
  int64_t count() const { return lower.size(0); }
  // True when every weight is 0 (the queries are frames).
  bool on_grid() const;
};

// The frames `frames` [Q] int64 themselves (weights 0).
QueryFrames grid_queries(const torch::Tensor& frames);

// `count` sorted times drawn uniformly over [0, T-1] frames (T >= 2).
QueryFrames continuous_queries(std::mt19937_64& rng, int64_t frames, int64_t count);

// The ground truth of `batch` at the query times, in the batch's units.
struct QueryTargets {
  torch::Tensor rot6d;            // [B,Q,J,6] local rotations (padded joints: identity)
  torch::Tensor root_normalized;  // [B,Q,3]
  torch::Tensor root;             // [B,Q,3] cm
  torch::Tensor positions;        // [B,Q,J,3] cm, FK of rot6d and root
  torch::Tensor times;            // [B,Q] seconds from each window's start
};

// `skeletons` are the dataset's (indexed by batch.skeleton_index); they give
// the parents for forward kinematics between frames. On the grid the batch's
// own tensors are selected, bit for bit.
QueryTargets query_targets(const data::Batch& batch, const QueryFrames& queries,
                           const std::vector<motion::Skeleton>& skeletons);

}  // namespace funphase::train
