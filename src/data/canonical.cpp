#include "funphase/data/canonical.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <string>
#include <vector>

#include <torch/torch.h>

#include "funphase/data/sides.h"
#include "funphase/motion/rotation.h"

namespace funphase::data {
namespace {

int64_t depth(const motion::Skeleton& skeleton, int64_t joint) {
  int64_t d = 0;
  for (int64_t j = joint; skeleton.parents[j] >= 0; j = skeleton.parents[j]) ++d;
  return d;
}

FacingJoints best_pair(const motion::Skeleton& skeleton, const std::vector<std::string>& keywords) {
  FacingJoints best;
  int64_t best_depth = 0;
  const int64_t count = skeleton.num_joints();
  for (int64_t l = 0; l < count; ++l) {
    SidedName left = sided_name(skeleton.names[l]);
    if (left.side != Side::Left) continue;
    bool relevant = std::any_of(keywords.begin(), keywords.end(),
                                [&](const std::string& k) { return left.key.find(k) != std::string::npos; });
    if (!relevant) continue;
    for (int64_t r = 0; r < count; ++r) {
      SidedName right = sided_name(skeleton.names[r]);
      if (right.side != Side::Right || right.key != left.key) continue;
      int64_t d = std::max(depth(skeleton, l), depth(skeleton, r));
      if (!best.found() || d < best_depth) {
        best = {l, r};
        best_depth = d;
      }
    }
  }
  return best;
}

}  // namespace

FacingJoints find_facing_joints(const motion::Skeleton& skeleton) {
  FacingJoints hips = best_pair(skeleton, {"upleg", "upperleg", "up_leg", "thigh", "hip"});
  if (hips.found()) return hips;
  return best_pair(skeleton, {"shoulder", "collar", "clavicle", "arm"});
}

torch::Tensor facing_directions(const torch::Tensor& positions, const torch::Tensor& root_rotations,
                                const FacingJoints& joints) {
  auto opts = positions.options();
  torch::Tensor up_z = torch::tensor({0.0, 0.0, 1.0}, opts);
  torch::Tensor fallback = motion::quat_rotate(root_rotations.to(positions.scalar_type()), up_z);
  fallback = fallback * torch::tensor({1.0, 0.0, 1.0}, opts);
  torch::Tensor forward = fallback;
  if (joints.found()) {
    torch::Tensor across = positions.select(-2, joints.left) - positions.select(-2, joints.right);
    // (left - right) x up with up = +Y is (-across_z, 0, across_x).
    torch::Tensor from_hips = torch::stack({-across.select(-1, 2), torch::zeros_like(across.select(-1, 0)),
                                            across.select(-1, 0)}, -1);
    torch::Tensor usable = (from_hips.norm(2, -1, true) > 1e-6);
    forward = torch::where(usable, from_hips, fallback);
  }
  torch::Tensor length = forward.norm(2, -1, true);
  // A root pointing straight up or down has no horizontal forward: say +Z.
  torch::Tensor unit_z = up_z.expand_as(forward);
  return torch::where(length > 1e-9, forward / length.clamp_min(1e-12), unit_z);
}

torch::Tensor facing_yaw(const torch::Tensor& facing) {
  return torch::atan2(facing.select(-1, 0), facing.select(-1, 2));
}

CanonicalMotion canonicalize(const torch::Tensor& rotations, const torch::Tensor& root_positions,
                             const torch::Tensor& positions, const FacingJoints& joints) {
  TORCH_CHECK(rotations.dim() == 3 && rotations.size(2) == 4, "canonicalize: rotations must be [T, J, 4]");
  TORCH_CHECK(root_positions.dim() == 2 && root_positions.size(1) == 3, "canonicalize: root must be [T, 3]");
  TORCH_CHECK(positions.dim() == 3 && positions.size(2) == 3, "canonicalize: positions must be [T, J, 3]");
  auto opts = root_positions.options();
  CanonicalMotion out;
  torch::Tensor facing = facing_directions(positions.select(0, 0), rotations.select(0, 0).select(0, 0), joints);
  out.yaw = facing_yaw(facing).item<double>();
  out.origin_x = root_positions[0][0].item<double>();
  out.origin_z = root_positions[0][2].item<double>();

  torch::Tensor origin = torch::tensor({out.origin_x, 0.0, out.origin_z}, opts);
  // Turn by -yaw about +Y: the quaternion (cos(-yaw/2), 0, sin(-yaw/2), 0).
  torch::Tensor turn = torch::tensor({std::cos(-out.yaw / 2), 0.0, std::sin(-out.yaw / 2), 0.0}, opts);
  out.root_positions = motion::quat_rotate(turn, root_positions - origin);
  out.positions = motion::quat_rotate(turn, positions - origin);
  out.rotations = rotations.clone();
  out.rotations.select(1, 0).copy_(
      motion::quat_multiply(turn.expand({rotations.size(0), 4}), rotations.select(1, 0).to(opts.dtype())));
  return out;
}

CanonicalMotion canonicalize_windows(const torch::Tensor& rotations, const torch::Tensor& root_positions,
                                     const torch::Tensor& positions, const FacingJoints& joints) {
  TORCH_CHECK(rotations.dim() == 4 && rotations.size(3) == 4, "canonicalize_windows: rotations must be [N, T, J, 4]");
  TORCH_CHECK(root_positions.dim() == 3 && root_positions.size(2) == 3, "canonicalize_windows: root must be [N, T, 3]");
  TORCH_CHECK(positions.dim() == 4 && positions.size(3) == 3, "canonicalize_windows: positions must be [N, T, J, 3]");
  const int64_t n = rotations.size(0), frames = rotations.size(1);
  auto opts = root_positions.options();
  // Each window's facing at its frame 0, then its yaw, turn and origin with
  // canonicalize's own scalar arithmetic (atan2 and cos/sin in double).
  const torch::Tensor facing =
      facing_directions(positions.select(1, 0), rotations.select(1, 0).select(1, 0), joints).contiguous();
  const torch::Tensor first_root = root_positions.select(1, 0).to(torch::kFloat64).contiguous();
  std::vector<double> turns, origins;
  for (int64_t w = 0; w < n; ++w) {
    const double yaw = facing_yaw(facing[w]).item<double>();
    turns.insert(turns.end(), {std::cos(-yaw / 2), 0.0, std::sin(-yaw / 2), 0.0});
    origins.insert(origins.end(), {first_root[w][0].item<double>(), 0.0, first_root[w][2].item<double>()});
  }
  const torch::Tensor turn = torch::tensor(turns, torch::kFloat64).to(opts.dtype()).view({n, 1, 4});
  const torch::Tensor origin = torch::tensor(origins, torch::kFloat64).to(opts.dtype()).view({n, 1, 3});
  CanonicalMotion out;
  out.root_positions = motion::quat_rotate(turn, root_positions - origin);
  out.positions = motion::quat_rotate(turn.unsqueeze(2), positions - origin.unsqueeze(2));
  out.rotations = rotations.clone();
  out.rotations.select(2, 0).copy_(
      motion::quat_multiply(turn.expand({n, frames, 4}), rotations.select(2, 0).to(opts.dtype())));
  return out;
}

}  // namespace funphase::data
