// Forward kinematics, level by level: every joint at depth d has its parent
// at depth d - 1, so one batched gather + matmul per depth level replaces one
// per joint (a 22-joint humanoid has about 8 levels).
#include "funphase/motion/kinematics.h"

#include <string>

#include <ATen/ExpandUtils.h>
#include <torch/torch.h>

#include "funphase/core/error.h"

namespace funphase::motion {
namespace {

struct Level {
  torch::Tensor joints;            // joint indices at this depth, [n] int64
  torch::Tensor parent_positions;  // index of each joint's parent within the previous level
};

// Groups joints by depth; `order` gets the joints level by level, so that
// inverse_order maps the concatenated levels back to joint order.
std::vector<Level> build_levels(const std::vector<int64_t>& parents, torch::Tensor& inverse_order,
                                const torch::Device& device) {
  const int64_t count = static_cast<int64_t>(parents.size());
  if (count == 0) throw Error("forward_kinematics: no joints");
  if (parents[0] != -1) throw Error("forward_kinematics: joint 0 must be the root (parent -1)");
  std::vector<int64_t> depth(static_cast<size_t>(count), 0);
  int64_t max_depth = 0;
  for (int64_t j = 1; j < count; ++j) {
    const int64_t p = parents[static_cast<size_t>(j)];
    if (p < 0 || p >= j) {
      throw Error("forward_kinematics: joint " + std::to_string(j) + " has parent " + std::to_string(p) +
                  "; parents must be earlier joints and only joint 0 may be a root");
    }
    depth[static_cast<size_t>(j)] = depth[static_cast<size_t>(p)] + 1;
    max_depth = std::max(max_depth, depth[static_cast<size_t>(j)]);
  }
  std::vector<std::vector<int64_t>> members(static_cast<size_t>(max_depth + 1));
  std::vector<int64_t> position_in_level(static_cast<size_t>(count), 0);
  for (int64_t j = 0; j < count; ++j) {
    auto& level = members[static_cast<size_t>(depth[static_cast<size_t>(j)])];
    position_in_level[static_cast<size_t>(j)] = static_cast<int64_t>(level.size());
    level.push_back(j);
  }
  std::vector<Level> levels;
  std::vector<int64_t> order;
  for (const auto& level : members) {
    std::vector<int64_t> parent_positions;
    for (int64_t j : level) {
      order.push_back(j);
      if (j > 0) parent_positions.push_back(position_in_level[static_cast<size_t>(parents[static_cast<size_t>(j)])]);
    }
    auto index_options = torch::TensorOptions().dtype(torch::kInt64);
    levels.push_back({torch::tensor(level, index_options).to(device),
                      torch::tensor(parent_positions, index_options).to(device)});
  }
  std::vector<int64_t> inverse(static_cast<size_t>(count));
  for (int64_t i = 0; i < count; ++i) inverse[static_cast<size_t>(order[static_cast<size_t>(i)])] = i;
  inverse_order = torch::tensor(inverse, torch::TensorOptions().dtype(torch::kInt64)).to(device);
  return levels;
}

}  // namespace

FkResult forward_kinematics(const torch::Tensor& local_rotations, const torch::Tensor& root_positions,
                            const torch::Tensor& offsets, const std::vector<int64_t>& parents) {
  const int64_t count = static_cast<int64_t>(parents.size());
  TORCH_CHECK(local_rotations.dim() >= 3 && local_rotations.size(-3) == count &&
                  local_rotations.size(-2) == 3 && local_rotations.size(-1) == 3,
              "forward_kinematics: local_rotations must be [..., ", count, ", 3, 3], got ",
              local_rotations.sizes());
  TORCH_CHECK(root_positions.dim() >= 1 && root_positions.size(-1) == 3,
              "forward_kinematics: root_positions must be [..., 3], got ", root_positions.sizes());
  TORCH_CHECK(offsets.dim() >= 2 && offsets.size(-2) == count && offsets.size(-1) == 3,
              "forward_kinematics: offsets must be [..., ", count, ", 3], got ", offsets.sizes());

  torch::Tensor inverse_order;
  const auto levels = build_levels(parents, inverse_order, local_rotations.device());

  // Expand everything to one batch shape up front (views, no copies) so the
  // per-level results can be concatenated.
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
  torch::Tensor root = root_positions.to(local_rotations.options()).expand(with_tail({3}));
  torch::Tensor local_offsets = offsets.to(local_rotations.options());
  const int64_t offset_axis = local_offsets.dim() - 2;

  std::vector<torch::Tensor> global_rotations;
  std::vector<torch::Tensor> positions;
  global_rotations.reserve(levels.size());
  positions.reserve(levels.size());
  global_rotations.push_back(rotations.index_select(-3, levels[0].joints));
  positions.push_back(root.unsqueeze(-2));
  for (size_t d = 1; d < levels.size(); ++d) {
    const Level& level = levels[d];
    torch::Tensor parent_rotation = global_rotations[d - 1].index_select(-3, level.parent_positions);
    torch::Tensor parent_position = positions[d - 1].index_select(-2, level.parent_positions);
    torch::Tensor offset = local_offsets.index_select(offset_axis, level.joints).unsqueeze(-1);
    positions.push_back(parent_position + torch::matmul(parent_rotation, offset).squeeze(-1));
    global_rotations.push_back(torch::matmul(parent_rotation, rotations.index_select(-3, level.joints)));
  }
  FkResult result;
  result.positions = torch::cat(positions, -2).index_select(-2, inverse_order);
  result.rotations = torch::cat(global_rotations, -3).index_select(-3, inverse_order);
  return result;
}

FkResult forward_kinematics(const torch::Tensor& local_rotations, const torch::Tensor& root_positions,
                            const Skeleton& skeleton) {
  return forward_kinematics(local_rotations, root_positions,
                            skeleton.offset_tensor(local_rotations.options()), skeleton.parents);
}

}  // namespace funphase::motion
