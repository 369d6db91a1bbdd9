#include "funphase/data/batch.h"

#include <algorithm>

#include <torch/torch.h>

#include "funphase/core/error.h"

namespace funphase::data {

Batch make_batch(const MotionDataset& dataset, const std::vector<WindowRef>& refs, torch::Device device) {
  if (refs.empty()) throw Error("make_batch: no windows given");
  torch::NoGradGuard no_grad;
  const int64_t batch = static_cast<int64_t>(refs.size());
  const int64_t frames = dataset.options().window_frames;
  const std::vector<Window> windows = dataset.windows_of(refs);
  int64_t joints = 0;
  for (const Window& w : windows) joints = std::max(joints, w.rot6d.size(1));

  Batch b;
  b.refs = refs;
  // Built on the CPU, moved once: one transfer per tensor, not per window.
  b.rot6d = torch::zeros({batch, frames, joints, 6});
  b.rot6d.select(-1, 0).fill_(1.0f);
  b.rot6d.select(-1, 4).fill_(1.0f);
  b.root = torch::empty({batch, frames, 3});
  b.positions = torch::zeros({batch, frames, joints, 3});
  b.times = torch::empty({batch, frames});
  b.joint_mask = torch::zeros({batch, joints}, torch::kBool);
  b.offsets = torch::zeros({batch, joints, 3});
  b.skeleton_index = torch::empty({batch}, torch::kLong);
  for (const auto& [kind, values] : dataset.label_values()) b.labels[kind] = torch::full({batch}, -1, torch::kLong);

  for (int64_t i = 0; i < batch; ++i) {
    const Window& w = windows[i];
    const int64_t j = w.rot6d.size(1);
    b.rot6d[i].narrow(1, 0, j).copy_(w.rot6d);
    b.root[i].copy_(w.root);
    b.positions[i].narrow(1, 0, j).copy_(w.positions);
    b.times[i].copy_(w.times);
    b.joint_mask[i].narrow(0, 0, j).fill_(true);
    b.offsets[i].narrow(0, 0, j).copy_(dataset.skeletons()[w.skeleton_index].offset_tensor());
    b.skeleton_index[i] = w.skeleton_index;
    for (const auto& [kind, value] : w.labels) {
      auto it = b.labels.find(kind);
      if (it != b.labels.end()) it->second[i] = dataset.label_index(kind, value);
    }
  }
  // Each window normalised with its own skeleton's statistics.
  std::vector<double> mean, std;
  for (const Window& w : windows) {
    const auto r = dataset.stats().root_of(dataset.skeletons()[static_cast<size_t>(w.skeleton_index)]);
    mean.insert(mean.end(), r.mean.begin(), r.mean.end());
    std.insert(std.end(), r.std.begin(), r.std.end());
  }
  b.root_mean = torch::tensor(mean, torch::kFloat64).to(torch::kFloat32).view({batch, 1, 3});
  b.root_std = torch::tensor(std, torch::kFloat64).to(torch::kFloat32).view({batch, 1, 3});
  b.root_normalized = (b.root - b.root_mean) / b.root_std;

  for (torch::Tensor* t : {&b.rot6d, &b.root, &b.root_normalized, &b.root_mean, &b.root_std, &b.positions, &b.times,
                           &b.joint_mask, &b.offsets, &b.skeleton_index})
    *t = t->to(device);
  for (auto& [kind, t] : b.labels) t = t.to(device);
  return b;
}

}  // namespace funphase::data
