// Left-right mirroring of motion on its own skeleton: training augmentation
// that shows a model every recorded motion and its mirror image (a limp on
// the left foot becomes one on the right).
//
// The mirror is the reflection M = diag(-1, 1, 1) of a frame in which the
// character faces +Z (a canonical window, canonical.h: left at +X). Joint j
// takes the motion of its partner p(j), the joint of the same name on the
// other side (LeftHand <-> RightHand, UpperArm_L <-> UpperArm_R; midline
// joints are their own partners), reflected. A reflected rotation is not a
// rotation, so each joint's frame is reflected back by S_j, a signed
// permutation with determinant -1:
//
//   G'_j = M G_p(j) S_j        (global rotations)
//   L'_j = S_parent(j)^T L_p(j) S_j,   L'_root = M L_root S_root,   root' = M root
//
// S_j depends on how the rig's joint frames were set up: on a rig whose
// identity pose (every rotation zero) stands left-right symmetric about
// x = 0 facing +Z it is M for every joint, but exported rigs rarely do
// (Bandai Namco's zero pose is folded: its limbs point along +X on the left
// and -X on the right, its hips' left-right axis is Y and its chest's Z). So each S_j is chosen
// among the signed permutations with determinant -1 that carry the joint's
// child bones (offsets) onto its partner's, which makes mirrored positions
// right; what the bones leave open (a twist about a limb's own axis, a joint
// without children) the motion decides: the mirrored mean local rotation
// of a joint's partner must match the joint's own (an elbow bends the same
// way on both sides, whatever one-sided gestures a set holds), with the
// root's taken in a frame that faces +Z. Mirroring twice is the identity
// (S_p(j) = S_j^T; a midline joint's S is its own inverse).
#pragma once

#include <cstdint>
#include <vector>

#include <torch/types.h>

#include "funphase/motion/skeleton.h"

namespace funphase::data {

// Partner of every joint by name (sides.h): [J] indices, p(p(j)) = j.
// Throws funphase::Error naming the skeleton and the joint when a sided joint
// has no partner or several, when partners' parents are not partners (the
// mirror image would not be the same tree), when the root is sided, or when
// no joint has a side at all.
std::vector<int64_t> mirror_partners(const motion::Skeleton& skeleton);

struct MirrorMap {
  std::vector<int64_t> partner;   // [J]: joint j takes the motion of partner[j]
  torch::Tensor reflections;      // [J, 3, 3] float32: S_j, signed permutations, det -1
  // Per joint, 1 + 2 cos(angle) between its mean local rotation and its
  // partner's mirrored, in [-1, 3]: 3 when they agree exactly.
  std::vector<double> agreement;
  int64_t frames = 0;             // frames the estimate was summed over
};

// Sums frames, then picks each S_j (see the file comment).
class MirrorEstimate {
 public:
  explicit MirrorEstimate(std::vector<int64_t> partner);
  // local_rotations [T, J, 3, 3] (float32 or float64), the root's turned
  // about +Y in each frame so the character faces +Z.
  void add(const torch::Tensor& local_rotations);
  int64_t frames() const { return frames_; }
  // Chooses each S_j (the file comment) on `skeleton`'s bones, carried
  // within a tenth of their length + 0.5 cm. Throws funphase::Error when no
  // frame was added or no reflection carries a joint's bones (the skeleton is
  // not left-right symmetric).
  MirrorMap finish(const motion::Skeleton& skeleton) const;

 private:
  std::vector<int64_t> partner_;
  torch::Tensor sum_;  // [J, 3, 3] float64: the local rotations summed
  int64_t frames_ = 0;
};

// Throws funphase::Error naming the skeleton and the bone unless every bone
// reflected by its parent's S lands on its partner's: |S_parent o_j -
// o_p(j)| <= 0.1 |o_j| + 0.5 cm (for another actor of the topology the map
// was estimated on, whose bones may differ).
void check_mirror_offsets(const motion::Skeleton& skeleton, const MirrorMap& map);

// Mirrors motion in a frame whose mirror plane is x = 0: local rotation
// matrices [T, J, 3, 3] and root positions [T, 3] (cm) on a skeleton with
// `parents` (parents[j] < j, root first). Returns the mirrored pair in the
// input's dtype; forward kinematics on them gives the mirrored positions.
struct MirroredMotion {
  torch::Tensor local_rotations;  // [T, J, 3, 3]
  torch::Tensor root_positions;   // [T, 3]
};
MirroredMotion mirror_motion(const torch::Tensor& local_rotations, const torch::Tensor& root_positions,
                             const std::vector<int64_t>& parents, const MirrorMap& map);

}  // namespace funphase::data
