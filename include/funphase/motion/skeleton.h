// A skeleton: joint names, parents and rest offsets, plus the joint graph
// used by graph positional encodings. Joints are in topological order: every
// parent index is smaller than its child's (BVH order satisfies this).
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

// Declared, not included: the struct is plain data, and the BVH reader (which
// builds one) must compile without LibTorch's headers. Callers of the two
// tensor functions include torch themselves.
namespace at {
class Tensor;
}
namespace c10 {
struct TensorOptions;
}

namespace funphase::motion {

using Vec3 = std::array<double, 3>;

struct Skeleton {
  // Which skeleton this is for a user: the name of the data source its clips
  // came from ("bandai_namco", "mann_dog"; data/sources.h), so that a run
  // trained on several can be asked to decode on one by name. "" when unnamed.
  // Not part of the topology: same_topology ignores it.
  std::string name;
  std::vector<std::string> names;    // unique, non-empty
  std::vector<int64_t> parents;      // -1 for a root; parents[j] < j otherwise
  std::vector<Vec3> offsets;         // rest translation from the parent, cm (root: its rest offset)
  // BVH rotation channel order per joint, a permutation of "XYZ" (see
  // rotation.h); used when writing the skeleton back to BVH.
  std::vector<std::string> euler_orders;
  // End Site offsets per joint (cm), kept so BVH round-trips; usually 0 or 1.
  std::vector<std::vector<Vec3>> end_sites;

  int64_t num_joints() const { return static_cast<int64_t>(names.size()); }
  // Index of the joint called `name`, or -1.
  int64_t index_of(const std::string& name) const;
  std::vector<int64_t> children(int64_t joint) const;
  // Offsets as a [J, 3] tensor (float32 unless `options` say otherwise).
  at::Tensor offset_tensor() const;
  at::Tensor offset_tensor(const c10::TensorOptions& options) const;
  // Symmetric 0/1 adjacency of the bone graph, [J, J] (no self loops;
  // float32 unless `options` say otherwise).
  at::Tensor adjacency() const;
  at::Tensor adjacency(const c10::TensorOptions& options) const;
  // Throws funphase::Error describing the first inconsistency (sizes differ,
  // a parent out of order, duplicate or empty names, bad euler order).
  void validate() const;
  // Same topology (names and parents); offsets may differ (several actors).
  bool same_topology(const Skeleton& other) const;
};

// Name fragments that mark a foot joint, case-insensitive: toe, toes, foot,
// ankle, hoof. "hand" is deliberately absent: on humans it is not a foot, so
// for a quadruped whose front feet are named like hands (the MANN dog:
// LeftHand/RightHand) pass {"foot", "hand"} to find_foot_joints.
const std::vector<std::string>& default_foot_patterns();

// Joints whose name contains any of `patterns` (case-insensitive). Where a
// chain matches several times (Foot and Toe), only the joints that are ends
// of matched chains are kept, i.e. a matched joint none of whose descendants
// also matched: toes over ankles. Empty when nothing matches.
std::vector<int64_t> find_foot_joints(const Skeleton& skeleton,
                                      const std::vector<std::string>& patterns = default_foot_patterns());

}  // namespace funphase::motion
