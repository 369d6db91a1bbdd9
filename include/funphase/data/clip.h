// A clip: one motion on one skeleton, in the form every model consumes:
// local joint rotations plus the global trajectory of the root joint.
#pragma once

#include <cstdint>
#include <map>
#include <string>

#include <torch/types.h>

#include "funphase/io/bvh.h"
#include "funphase/motion/skeleton.h"

namespace funphase::data {

struct Clip {
  std::string name;                          // file stem, unique within a dataset
  std::string source;                        // path it was read from ("" if generated)
  motion::Skeleton skeleton;                 // joint 0 is the root that carries the trajectory
  double fps = 30.0;                         // frames per second, > 0 (from BVH: 1 / Frame Time,
                                             // snapped to an integer within 0.01%: 0.0333333 -> 30)
  torch::Tensor rotations;                   // [T, J, 4] float32 local quaternions (w, x, y, z)
  torch::Tensor root_positions;              // [T, 3] float32 global root position, cm, Y up
  std::map<std::string, std::string> labels; // e.g. {"style": "happy", "content": "walk"}
  // Split named by the dataset's own lists ("train" or "test", e.g. MANN's
  // PAN split files); "" when the dataset names none (the seed decides).
  std::string predefined_split;

  int64_t num_frames() const { return rotations.defined() ? rotations.size(0) : 0; }
  int64_t num_joints() const { return skeleton.num_joints(); }
  double duration_seconds() const { return num_frames() / fps; }
};

// Converts parsed BVH to a clip. The root of the clip is the shallowest joint
// that carries the trajectory: when the file's ROOT is static (all its
// channels constant, as Bandai Namco's joint_Root) and has a single child, the
// ROOT is folded into that child (its transform composed in) and dropped.
// A single-child ROOT without End Sites whose child has translation channels
// is folded as well, even when it moves (joint_Root moves in a few Bandai
// Namco clips while Hips carries the rest of the trajectory): composing the
// two transforms is exact, and every clip of a dataset keeps one topology.
// Translation channels of non-root joints are ignored (bones keep their
// OFFSET); a joint's translation channels replace its OFFSET as Blender and
// three.js read them. Throws funphase::InputError for files with several
// ROOTs (name of `source_name` in the message).
Clip clip_from_bvh(const io::Bvh& bvh, const std::string& name, const std::string& source_name);

// Back to BVH: the root gets 6 channels (Xposition Yposition Zposition + its
// euler order), every other joint 3 rotation channels in its euler order.
io::Bvh clip_to_bvh(const Clip& clip);

// Throws funphase::Error naming the clip unless its tensors agree with its
// skeleton: rotations [T, J, 4], root_positions [T, 3], T >= 1, fps > 0, all
// values finite.
void validate_clip(const Clip& clip);

}  // namespace funphase::data
