// A batch of windows as model input tensors. Windows on different skeletons
// are padded to the batch's largest joint count Jmax: padded joints carry the
// identity rotation in 6D ([1 0 0 0 1 0]), zero positions and offsets, and a
// false joint_mask.
#pragma once

#include <map>
#include <string>
#include <vector>

#include <torch/types.h>

#include "funphase/data/dataset.h"

namespace funphase::data {

struct Batch {
  torch::Tensor rot6d;            // [B, T, Jmax, 6] float32, canonical frame
  torch::Tensor root;             // [B, T, 3] float32 root position, cm
  torch::Tensor root_normalized;  // [B, T, 3] (root - root_mean) / root_std
  torch::Tensor root_mean;        // [B, 1, 3] cm: each window's skeleton's (NormalizationStats::root_of)
  torch::Tensor root_std;         // [B, 1, 3] cm
  torch::Tensor positions;        // [B, T, Jmax, 3] float32 global positions (FK), cm
  torch::Tensor times;            // [B, T] float32 seconds from each window's start
  torch::Tensor joint_mask;       // [B, Jmax] bool, true for real joints
  torch::Tensor offsets;          // [B, Jmax, 3] float32 rest offsets, cm
  torch::Tensor skeleton_index;   // [B] int64 into MotionDataset::skeletons()
  // Per label kind of the dataset's vocabulary: [B] int64 index into
  // label_values()[kind], -1 where the window's clip has no (known) label.
  std::map<std::string, torch::Tensor> labels;
  std::vector<WindowRef> refs;    // the windows, in batch order
  int64_t size() const { return static_cast<int64_t>(refs.size()); }
};

// Assembles the windows `refs` (non-empty) of `dataset` on `device`.
// Throws funphase::Error for an empty list or a ref outside the dataset.
Batch make_batch(const MotionDataset& dataset, const std::vector<WindowRef>& refs, torch::Device device);

}  // namespace funphase::data
