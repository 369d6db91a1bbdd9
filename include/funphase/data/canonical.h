// Root motion and the canonical frame of a motion window: where the
// character faces, and the same motion moved to the origin facing +Z.
//
// Facing: the horizontal direction perpendicular to the line from the right
// to the left hip joint (or shoulder joint when there are no hips), i.e.
// forward = (left - right) x up projected on the ground plane (Y up; a
// character facing +Z has its left side at +X). Without a left/right pair the
// root's local +Z axis, turned by the root rotation, is used.
#pragma once

#include <cstdint>

#include <torch/types.h>

#include "funphase/motion/skeleton.h"

namespace funphase::data {

struct FacingJoints {
  int64_t left = -1;   // joint index, -1 when no pair was found
  int64_t right = -1;
  bool found() const { return left >= 0 && right >= 0; }
};

// Left/right pair used for facing. Sides are read from names as sides.h
// says (Left/Right, _L/_R, .L/.R, L_/R_, Bip01_L_Thigh); the two joints of a
// pair have the same name once the side marker is removed. Hip pairs (up-leg, upper-leg, thigh, hip) are
// preferred over shoulder pairs (shoulder, collar, clavicle, arm); among
// several, the one closest to the root wins. {-1, -1} when none.
FacingJoints find_facing_joints(const motion::Skeleton& skeleton);

// Unit facing directions [..., 3] (y = 0) from global positions
// [..., J, 3] (cm) and root rotations [..., 4] (w, x, y, z; only used for the
// fallback). Where the hips are degenerate (horizontal distance < 1e-6 cm)
// the fallback applies too.
torch::Tensor facing_directions(const torch::Tensor& positions, const torch::Tensor& root_rotations,
                                const FacingJoints& joints);

// Yaw about +Y of facing directions [..., 3]: atan2(x, z), 0 facing +Z, in (-pi, pi].
torch::Tensor facing_yaw(const torch::Tensor& facing);

// A window moved into its canonical frame.
struct CanonicalMotion {
  torch::Tensor rotations;       // [T, J, 4] local quaternions; only the root's changed
  torch::Tensor root_positions;  // [T, 3] cm; frame 0 at (0, y0, 0)
  torch::Tensor positions;       // [T, J, 3] global positions in the canonical frame (if given)
  double yaw = 0.0;              // radians: the window's original facing yaw at frame 0
  double origin_x = 0.0;         // cm: the root's x and z at frame 0, subtracted
  double origin_z = 0.0;
};

// Puts a window in its canonical frame: subtracts the root's ground-plane
// position (x, z) at frame 0 (height kept), then turns everything about +Y by
// -yaw so the character faces +Z at frame 0: the root rotation is
// pre-multiplied by that turn, root trajectory and positions are rotated.
// rotations [T, J, 4], root_positions [T, 3], positions [T, J, 3] global
// positions of the same frames (from forward kinematics; used for facing and
// transformed alongside). Float32 or float64; result in the same dtype.
CanonicalMotion canonicalize(const torch::Tensor& rotations, const torch::Tensor& root_positions,
                             const torch::Tensor& positions, const FacingJoints& joints);

// canonicalize for N windows of one skeleton at once: rotations [N, T, J, 4],
// root_positions [N, T, 3], positions [N, T, J, 3], each window put in its own
// canonical frame (its frame 0's facing and ground position). The yaw and its
// turn are computed per window with the same scalar functions as canonicalize,
// so a window's result does not depend on how many share the call; the rest is
// the same elementwise arithmetic on the whole block. Returns [N, ...] tensors
// of the same shapes and dtypes (yaw and origins are not returned).
CanonicalMotion canonicalize_windows(const torch::Tensor& rotations, const torch::Tensor& root_positions,
                                     const torch::Tensor& positions, const FacingJoints& joints);

}  // namespace funphase::data
