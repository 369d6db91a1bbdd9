// Forward kinematics as the per-joint recursion over a topologically sorted
// tree. Each step is one batched 3x3 matmul over every frame; grouping joints
// by depth into fewer, larger matmuls measured slower on CPU (16 ms vs
// 6.7 ms CPU time for 64 x 60 frames x 22 joints, one thread, loaded
// 2-core machine) because of the extra gathers and copies.
#include "funphase/motion/kinematics.h"

#include <string>

#include <ATen/ExpandUtils.h>
#include <torch/torch.h>

#include "funphase/core/error.h"

namespace funphase::motion {
namespace {

void check_parents(const std::vector<int64_t>& parents) {
  const int64_t count = static_cast<int64_t>(parents.size());
  if (count == 0) throw Error("forward_kinematics: no joints");
  if (parents[0] != -1) throw Error("forward_kinematics: joint 0 must be the root (parent -1)");
  for (int64_t j = 1; j < count; ++j) {
    const int64_t p = parents[static_cast<size_t>(j)];
    if (p < 0 || p >= j) {
      throw Error("forward_kinematics: joint " + std::to_string(j) + " has parent " + std::to_string(p) +
                  "; parents must be earlier joints and only joint 0 may be a root");
    }
  }
}

}  // namespace

FkResult forward_kinematics(const torch::Tensor& local_rotations, const torch::Tensor& root_positions,
                            const torch::Tensor& offsets, const std::vector<int64_t>& parents) {
  const int64_t count = static_cast<int64_t>(parents.size());
  check_parents(parents);
  TORCH_CHECK(local_rotations.dim() >= 3 && local_rotations.size(-3) == count &&
                  local_rotations.size(-2) == 3 && local_rotations.size(-1) == 3,
              "forward_kinematics: local_rotations must be [..., ", count, ", 3, 3], got ",
              local_rotations.sizes());
  TORCH_CHECK(root_positions.dim() >= 1 && root_positions.size(-1) == 3,
              "forward_kinematics: root_positions must be [..., 3], got ", root_positions.sizes());
  TORCH_CHECK(offsets.dim() >= 2 && offsets.size(-2) == count && offsets.size(-1) == 3,
              "forward_kinematics: offsets must be [..., ", count, ", 3], got ", offsets.sizes());

  // One batch shape for every joint (expand makes views, not copies) so the
  // per-joint results stack.
  auto rot_batch = local_rotations.sizes().slice(0, local_rotations.dim() - 3);
  auto root_batch = root_positions.sizes().slice(0, root_positions.dim() - 1);
  auto offset_batch = offsets.sizes().slice(0, offsets.dim() - 2);
  std::vector<int64_t> batch = at::infer_size(at::infer_size(rot_batch, root_batch), offset_batch);
  auto with_tail = [&](std::initializer_list<int64_t> tail) {
    std::vector<int64_t> shape = batch;
    shape.insert(shape.end(), tail);
    return shape;
  };
  torch::Tensor rotations = local_rotations.expand(with_tail({count, 3, 3}));
  // [..., J, 3, 1] so that each joint's offset is a column for matmul.
  torch::Tensor local_offsets = offsets.to(local_rotations.options()).unsqueeze(-1);

  std::vector<torch::Tensor> global_rotations;
  std::vector<torch::Tensor> positions;
  global_rotations.reserve(static_cast<size_t>(count));
  positions.reserve(static_cast<size_t>(count));
  global_rotations.push_back(rotations.select(-3, 0));
  positions.push_back(root_positions.to(local_rotations.options()).expand(with_tail({3})));
  for (int64_t j = 1; j < count; ++j) {
    const auto parent = static_cast<size_t>(parents[static_cast<size_t>(j)]);
    const torch::Tensor& parent_rotation = global_rotations[parent];
    torch::Tensor bone = torch::matmul(parent_rotation, local_offsets.select(-3, j)).squeeze(-1);
    positions.push_back(positions[parent] + bone);
    global_rotations.push_back(torch::matmul(parent_rotation, rotations.select(-3, j)));
  }
  FkResult result;
  result.positions = torch::stack(positions, -2);
  result.rotations = torch::stack(global_rotations, -3);
  return result;
}

FkResult forward_kinematics(const torch::Tensor& local_rotations, const torch::Tensor& root_positions,
                            const Skeleton& skeleton) {
  return forward_kinematics(local_rotations, root_positions,
                            skeleton.offset_tensor(local_rotations.options()), skeleton.parents);
}

}  // namespace funphase::motion
