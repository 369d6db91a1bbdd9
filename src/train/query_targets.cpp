#include "funphase/train/query_targets.h"

#include <algorithm>

#include <torch/torch.h>

#include "funphase/motion/kinematics.h"
#include "funphase/motion/rotation.h"

namespace funphase::train {

bool QueryFrames::on_grid() const { return !weight.defined() || weight.numel() == 0 || weight.abs().max().item<float>() == 0.0f; }

QueryFrames grid_queries(const torch::Tensor& frames) {
  return {frames.to(torch::kInt64), torch::zeros({frames.size(0)}, torch::kFloat32)};
}

QueryFrames continuous_queries(std::mt19937_64& rng, int64_t frames, int64_t count) {
  std::uniform_real_distribution<double> at(0.0, static_cast<double>(frames - 1));
  std::vector<double> times(static_cast<size_t>(count));
  for (auto& t : times) t = at(rng);
  std::sort(times.begin(), times.end());
  std::vector<int64_t> lower(times.size());
  std::vector<float> weight(times.size());
  for (size_t i = 0; i < times.size(); ++i) {
    // The last interval owns its right end, so lower + 1 is always a frame.
    lower[i] = std::min<int64_t>(static_cast<int64_t>(times[i]), frames - 2);
    weight[i] = static_cast<float>(times[i] - static_cast<double>(lower[i]));
  }
  return {torch::tensor(lower, torch::kInt64), torch::tensor(weight, torch::kFloat32)};
}

namespace {

torch::Tensor lerp_frames(const torch::Tensor& x, const torch::Tensor& lo, const torch::Tensor& hi,
                          const torch::Tensor& w) {
  // x [B,T,...]; w [Q] broadcast over the batch and trailing axes.
  std::vector<int64_t> shape(static_cast<size_t>(x.dim()), 1);
  shape[1] = w.size(0);
  auto wv = w.view(shape);
  auto a = x.index_select(1, lo), b = x.index_select(1, hi);
  return a + (b - a) * wv;
}

}  // namespace

QueryTargets query_targets(const data::Batch& batch, const QueryFrames& queries,
                           const std::vector<motion::Skeleton>& skeletons) {
  auto device = batch.rot6d.device();
  auto lo = queries.lower.to(device);
  QueryTargets out;
  if (queries.on_grid()) {
    out.rot6d = batch.rot6d.index_select(1, lo);
    out.root_normalized = batch.root_normalized.index_select(1, lo);
    out.root = batch.root.index_select(1, lo);
    out.positions = batch.positions.index_select(1, lo);
    out.times = batch.times.index_select(1, lo);
    return out;
  }
  const int64_t T = batch.rot6d.size(1), J = batch.rot6d.size(2);
  auto hi = (lo + 1).clamp_max(T - 1);
  auto w = queries.weight.to(device).to(batch.rot6d.scalar_type());
  const int64_t B = batch.rot6d.size(0), Q = lo.size(0);

  auto quat = motion::matrix_to_quat(motion::sixd_to_matrix(batch.rot6d));  // [B,T,J,4]
  auto q = motion::quat_slerp(quat.index_select(1, lo), quat.index_select(1, hi),
                              w.view({1, Q, 1}).expand({B, Q, J}));
  auto matrices = motion::quat_to_matrix(q);  // [B,Q,J,3,3]
  out.rot6d = motion::matrix_to_6d(matrices);
  out.root_normalized = lerp_frames(batch.root_normalized, lo, hi, w);
  out.root = lerp_frames(batch.root, lo, hi, w);
  out.times = lerp_frames(batch.times, lo, hi, w);

  out.positions = torch::zeros({B, Q, J, 3}, batch.positions.options());
  auto skeleton_index = batch.skeleton_index.to(device);
  for (size_t s = 0; s < skeletons.size(); ++s) {
    auto rows = (skeleton_index == static_cast<int64_t>(s)).nonzero().flatten();
    if (rows.numel() == 0) continue;
    // Padding joints (beyond this skeleton's) hang off the root with zero
    // offsets; their positions are masked everywhere downstream.
    std::vector<int64_t> parents = skeletons[s].parents;
    parents.resize(static_cast<size_t>(std::max<int64_t>(J, static_cast<int64_t>(parents.size()))), 0);
    parents.resize(static_cast<size_t>(J));
    auto pos = motion::forward_kinematics(matrices.index_select(0, rows), out.root.index_select(0, rows),
                                          batch.offsets.index_select(0, rows).unsqueeze(1), parents)
                   .positions;
    out.positions.index_copy_(0, rows, pos);
  }
  return out;
}

}  // namespace funphase::train
