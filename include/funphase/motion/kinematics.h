// Forward kinematics and the quantities derived from global positions.
// Y is up; lengths in cm; differentiable with respect to rotations and root.
#pragma once

#include <cstdint>
#include <vector>

#include <torch/types.h>

#include "funphase/motion/skeleton.h"

namespace funphase::motion {

struct FkResult {
  torch::Tensor positions;  // [..., J, 3] global joint positions, cm
  torch::Tensor rotations;  // [..., J, 3, 3] global joint rotations
};

// local_rotations [..., J, 3, 3]; root_positions [..., 3] (global position of
// joint 0, the root); offsets [J, 3] or broadcastable to [..., J, 3]; parents
// of length J with parents[0] == -1 and parents[j] < j.
// p_j = p_parent + G_parent * offset_j, G_j = G_parent * L_j, G_root = L_root.
FkResult forward_kinematics(const torch::Tensor& local_rotations, const torch::Tensor& root_positions,
                            const torch::Tensor& offsets, const std::vector<int64_t>& parents);

// Convenience overload taking the skeleton's offsets and parents.
FkResult forward_kinematics(const torch::Tensor& local_rotations, const torch::Tensor& root_positions,
                            const Skeleton& skeleton);

}  // namespace funphase::motion
