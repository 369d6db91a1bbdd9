// MotionDataset's normalisation statistics (dataset.h): sums over every
// training window in its own canonical frame, computed without building the
// windows one by one.
#include "funphase/data/dataset.h"

#include <algorithm>
#include <vector>

#include <torch/torch.h>

#include "funphase/motion/rotation.h"

namespace funphase::data {

namespace {

// One topology's running sums over its training windows' frames, float64.
struct WindowSums {
  torch::Tensor sum6, sq6;        // [J, 6]
  torch::Tensor root_sum, root_sq;  // [3]
  int64_t frames = 0;
};

// Adds to `sums` the canonical 6D rotations and root positions of the
// windows of `clip` that start at `starts` (each `frames` long, speed 1, not
// mirrored), the same values MotionDataset::window gives them, without
// building each window. A window's canonical frame (canonicalize) changes
// only the root joint's rotation and the root trajectory, so every other
// joint's 6D is the clip's own, counted once for each window that covers
// its frame; the root's are computed for blocks of windows at once, with
// window()'s operations in its order and dtypes. One window at a time, the
// per-operation overhead of small tensors made this most of a dataset's
// construction (44,244 Bandai Namco windows: about 20 s of one core).
void add_window_sums(const Clip& clip, const torch::Tensor& positions, const FacingJoints& facing,
                     const std::vector<int64_t>& starts, int64_t frames, WindowSums& sums) {
  if (starts.empty()) return;
  const auto real = clip.root_positions.options();
  const int64_t clip_frames = clip.num_frames();
  // Joints other than the root: each frame's 6D times the windows covering it.
  std::vector<double> covering(static_cast<size_t>(clip_frames) + 1, 0.0);
  for (int64_t start : starts) {
    covering[static_cast<size_t>(start)] += 1;
    covering[static_cast<size_t>(start + frames)] -= 1;
  }
  for (size_t f = 1; f < covering.size(); ++f) covering[f] += covering[f - 1];
  covering.pop_back();
  const torch::Tensor weight = torch::tensor(covering, torch::kFloat64);  // [clip_frames]
  const int64_t others = clip.num_joints() - 1;
  const torch::Tensor own6 = motion::matrix_to_6d(motion::quat_to_matrix(clip.rotations))
                                 .narrow(1, 1, others)
                                 .to(torch::kFloat64)
                                 .flatten(1);  // [clip_frames, others·6]
  sums.sum6.narrow(0, 1, others).add_(weight.matmul(own6).view({others, 6}));
  sums.sq6.narrow(0, 1, others).add_(weight.matmul(own6.square()).view({others, 6}));
  // The root joint and trajectory, a block of windows at a time: about 2^18
  // window frames, whatever the window length (tens of MB of temporaries).
  const int64_t block_windows = std::max<int64_t>(1, (int64_t{1} << 18) / frames);
  const torch::Tensor all_starts = torch::tensor(starts, torch::kInt64);
  const torch::Tensor offsets = torch::arange(frames, torch::kInt64);
  for (int64_t first = 0; first < all_starts.size(0); first += block_windows) {
    const torch::Tensor block = all_starts.narrow(0, first, std::min(block_windows, all_starts.size(0) - first));
    const int64_t n = block.size(0);
    // Frame 0's facing and ground position, as canonicalize takes them.
    const torch::Tensor facing_at_start = facing_directions(
        positions.index_select(0, block), clip.rotations.index_select(0, block).select(1, 0), facing);
    const torch::Tensor yaw = facing_yaw(facing_at_start).to(torch::kFloat64);
    const torch::Tensor half = -yaw / 2;
    const torch::Tensor zero = torch::zeros_like(half);
    const torch::Tensor turn = torch::stack({half.cos(), zero, half.sin(), zero}, -1).to(real).unsqueeze(1);  // [n,1,4]
    torch::Tensor origin = clip.root_positions.index_select(0, block).clone();
    origin.select(1, 1).zero_();
    const torch::Tensor index = (block.unsqueeze(1) + offsets).flatten();  // [n·frames]
    const torch::Tensor root =
        motion::quat_rotate(turn, clip.root_positions.index_select(0, index).view({n, frames, 3}) - origin.unsqueeze(1));
    const torch::Tensor root_rotation =
        motion::quat_multiply(turn.expand({n, frames, 4}),
                              clip.rotations.select(1, 0).index_select(0, index).view({n, frames, 4}).to(real.dtype()))
            .to(clip.rotations.scalar_type());
    const torch::Tensor root6 = motion::matrix_to_6d(motion::quat_to_matrix(root_rotation)).to(torch::kFloat64);
    sums.sum6.select(0, 0).add_(root6.flatten(0, 1).sum(0));
    sums.sq6.select(0, 0).add_(root6.square().flatten(0, 1).sum(0));
    const torch::Tensor root64 = root.to(torch::kFloat64);
    sums.root_sum += root64.flatten(0, 1).sum(0);
    sums.root_sq += root64.square().flatten(0, 1).sum(0);
    sums.frames += n * frames;
  }
}

}  // namespace

void MotionDataset::compute_statistics() {
  NormalizationStats& stats = meta_.stats;
  stats = NormalizationStats{};
  // Running sums in float64, per topology.
  std::vector<WindowSums> sums;
  for (const auto& clip : clips_) {
    if (stats.topology_of(clip.skeleton) >= 0) continue;
    stats.topologies.push_back({clip.skeleton.names, clip.skeleton.parents, {}, {}, {}});
    sums.push_back({torch::zeros({clip.num_joints(), 6}, torch::kFloat64),
                    torch::zeros({clip.num_joints(), 6}, torch::kFloat64), torch::zeros({3}, torch::kFloat64),
                    torch::zeros({3}, torch::kFloat64), 0});
  }
  // The train windows are clip-major: one pass per clip.
  const auto& train = windows(Split::Train);
  torch::NoGradGuard no_grad;
  for (size_t first = 0; first < train.size();) {
    const int64_t c = train[first].clip;
    std::vector<int64_t> starts;
    for (; first < train.size() && train[first].clip == c; ++first) starts.push_back(train[first].start);
    const Clip& clip = clips_[static_cast<size_t>(c)];
    add_window_sums(clip, positions_[static_cast<size_t>(c)], clip_facing_[static_cast<size_t>(c)], starts,
                    options_.window_frames, sums[static_cast<size_t>(stats.topology_of(clip.skeleton))]);
  }
  torch::Tensor root_sum = torch::zeros({3}, torch::kFloat64), root_sq = torch::zeros({3}, torch::kFloat64);
  int64_t root_count = 0;
  for (const auto& t : sums) {
    root_sum += t.root_sum;
    root_sq += t.root_sq;
    root_count += t.frames;
  }
  auto mean_std = [](const torch::Tensor& sum, const torch::Tensor& sq, int64_t n, double floor) {
    torch::Tensor mean = sum / static_cast<double>(n);
    torch::Tensor var = (sq / static_cast<double>(n) - mean.square()).clamp_min(0);
    return std::pair{mean, var.sqrt().clamp_min(floor)};
  };
  auto root_normalization = [&](const torch::Tensor& sum, const torch::Tensor& sq, int64_t n) {
    RootNormalization r;
    if (n == 0) return r;
    auto [mean, std] = mean_std(sum, sq, n, 1e-3);
    for (int a = 0; a < 3; ++a) {
      r.mean[a] = mean[a].item<double>();
      r.std[a] = std[a].item<double>();
    }
    return r;
  };
  const RootNormalization pooled = root_normalization(root_sum, root_sq, root_count);
  stats.root_mean = pooled.mean;
  stats.root_std = pooled.std;
  for (size_t t = 0; t < stats.topologies.size(); ++t) {
    auto& topo = stats.topologies[t];
    const int64_t joints = static_cast<int64_t>(topo.names.size());
    // A topology without train windows (its clips all held out) takes the
    // pooled root normalisation, as an unseen skeleton would.
    const WindowSums& sum = sums[t];
    topo.root = sum.frames > 0 ? root_normalization(sum.root_sum, sum.root_sq, sum.frames) : pooled;
    if (sum.frames > 0) {
      auto [mean, std] = mean_std(sum.sum6, sum.sq6, sum.frames, 1e-4);
      topo.rot6d_mean = mean.to(torch::kFloat32);
      topo.rot6d_std = std.to(torch::kFloat32);
    } else {
      topo.rot6d_mean = torch::zeros({joints, 6});
      topo.rot6d_std = torch::ones({joints, 6});
    }
  }
}

}  // namespace funphase::data
