// In-betweening evaluation (paper supp. §9, Table 7): windows of a fixed
// length are rebuilt from keyframes every K frames, by the model (encoder
// sees only the keyframes, decoder every frame) and by SLERP (spherical
// interpolation of every joint's rotation, linear interpolation of the root,
// between the same keyframes). Keyframes are the window-local frames whose
// index is a multiple of K, plus the window's last frame.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "funphase/data/dataset.h"
#include "funphase/train/run.h"

namespace funphase::train {

struct InbetweenRow {
  int64_t keyframe_distance = 0;
  double model_position_cm = 0;  // mean joint position error over all frames (FK, cm)
  double slerp_position_cm = 0;
  double model_rotation_rad = 0; // mean geodesic error of local rotations
  double slerp_rotation_rad = 0;
  // The model with its keyframes enforced (enforce_keyframes below).
  double enforced_position_cm = 0;
  double enforced_rotation_rad = 0;
  int64_t windows = 0;
};

// The SLERP rebuild of windows [B,T,J,6] / root [B,T,3] from the frames
// `keys` (ascending window indices, first 0, last T-1): returns 6D and root.
std::pair<torch::Tensor, torch::Tensor> slerp_inbetween(const torch::Tensor& rot6d, const torch::Tensor& root,
                                                        const std::vector<int64_t>& keys);

// The model's in-betweening made to pass through its keyframes: the error
// at each keyframe (the rotation taking the prediction to the truth, left
// multiplied, per joint; the root offset) is interpolated between the
// keyframes as slerp_inbetween interpolates poses, and taken off every
// frame. At a keyframe the result is the truth; a prediction off by one
// constant rotation or root offset comes back exact everywhere; between
// keyframes it keeps the model's motion. `pred_*` / `truth_*` as in
// slerp_inbetween ([B,T,J,6], root [B,T,3] in one unit); only the keyframes
// of the truth are read. Returns 6D and root.
std::pair<torch::Tensor, torch::Tensor> enforce_keyframes(const torch::Tensor& pred_rot6d, const torch::Tensor& pred_root,
                                                          const torch::Tensor& truth_rot6d, const torch::Tensor& truth_root,
                                                          const std::vector<int64_t>& keys);

// enforce_keyframes on whole clips of the same rate, skeleton and length:
// `decoded` (the in-betweened clip) made to pass through the frames of
// `source` whose index is a multiple of `every`, and its last frame (the
// keyframes `funphase inbetween` encodes). Throws funphase::Error when the
// two clips differ in frames or joints.
data::Clip enforce_clip_keyframes(const data::Clip& decoded, const data::Clip& source, int64_t every);

// Window-local keyframes for distance K in a window of T frames.
std::vector<int64_t> keyframes(int64_t frames, int64_t distance);

// Evaluates `trained` on the windows of `split` of `clips` (cut into
// non-overlapping windows of `window_frames` at the run's frame rate, split
// as the run's dataset was, its cut in time included) for each distance. At
// most `max_windows` windows, spread evenly. With `clips_carry_split` every
// clip's predefined_split is taken as it is and the run's cut in time is not
// applied again (the clips are parts that evaluation already cut).
std::vector<InbetweenRow> evaluate_inbetween(TrainedModel& trained, std::vector<data::Clip> clips,
                                             data::Split split, const std::vector<int64_t>& distances,
                                             int64_t window_frames, int64_t max_windows = 512,
                                             bool clips_carry_split = false);

}  // namespace funphase::train
