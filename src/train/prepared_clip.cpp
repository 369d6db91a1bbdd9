#include "prepared_clip.h"

#include <cmath>

#include "funphase/data/resample.h"
#include "funphase/motion/kinematics.h"
#include "funphase/motion/rotation.h"

namespace funphase::train {

PreparedClip prepare_clip(const data::Clip& clip, double fps, const data::NormalizationStats& stats) {
  PreparedClip p;
  p.clip = std::abs(clip.fps - fps) > 1e-9 ? data::resample(clip, fps) : clip;
  p.positions = motion::forward_kinematics(motion::quat_to_matrix(p.clip.rotations), p.clip.root_positions,
                                           p.clip.skeleton)
                    .positions;
  p.facing = data::find_facing_joints(p.clip.skeleton);
  p.root = root_stats(stats, p.clip.skeleton);
  return p;
}

}  // namespace funphase::train
