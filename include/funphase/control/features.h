// What the controller reads and predicts each frame, and how those vectors
// are computed from a clip (docs/controller.md lists every slice).
//
// The character frame of frame t: origin at the root's ground projection
// (x, 0, z), axes turned by the facing yaw (data/canonical.h: the character
// faces +Z of its frame, its left side is +X). The facing directions are
// smoothed over ±kFacingSmoothSeconds so the pelvis twist of the gait does
// not swing the frame every step.
//
// Input  x_t = [trajectory(t) | pose(t) | style | phase(t)]
//   trajectory: for k = -P..F (P past, F future samples, every
//     sample_seconds): root ground position (x, z) and facing direction
//     (x, z) in the character frame of t: 4·(P+1+F) values, cm and unit.
//   pose: J·3 joint positions relative to the origin in the character frame
//     (y is the height), J·6 local rotations in 6D (the root's relative to
//     the character frame), J·3 joint velocities (cm/s, character frame).
//   style: one-hot over the run's styles (none when it has none).
//   phase: the phase-manifold vector (none without phase). The motion
//     network reads it as well as the gating, since it predicts the phase
//     update, which depends on where on the cycle the character is.
// Gating g_t = the phase-manifold vector of frame t ([2C]; Eq. 2), or, for
//   the no-phase ablation, the pose's J·3 joint velocities.
// Output y_t = [pose(t+1) | root update | future trajectory(t+1) | phase update]
//   root update: displacement of the character frame from t to t+1 (x, z in
//     the frame of t, cm) and its turn (radians).
//   future trajectory: the F future samples of trajectory(t+1) (in the frame
//     of t+1), what the next step's input is blended from.
//   phase update: per phase channel c (the pair (a·sin 2πs, a·cos 2πs)
//     of Eq. 2), the advance of its angle atan2(sin, cos) from t to t+1
//     (radians, wrapped to (−π, π]) and its amplitude a at t+1: 2 values a
//     channel, in the manifold's channel order (absent without phase).
//     Generation turns each channel by the predicted advance and sets the
//     predicted amplitude, so the phase keeps rotating at the predicted rate
//     and its amplitude cannot run away as a summed raw difference would.
#pragma once

#include <cstdint>
#include <vector>

#include <nlohmann/json_fwd.hpp>
#include <torch/types.h>

#include "funphase/data/clip.h"

namespace funphase::control {

inline constexpr double kFacingSmoothSeconds = 0.5;

struct FeatureConfig {
  int64_t past_samples = 6;        // P >= 1
  int64_t future_samples = 6;      // F >= 1
  double sample_seconds = 1.0 / 6; // spacing of trajectory samples, > 0 (rounded to whole frames, >= 1)
  bool use_style = true;           // one-hot style input when the data has style labels
  void validate(const std::string& source) const;
};
void to_json(nlohmann::json& j, const FeatureConfig& c);
void from_json(const nlohmann::json& j, FeatureConfig& c);

// Sizes and offsets of the vectors above.
struct FeatureLayout {
  int64_t joints = 0;
  int64_t past = 0, future = 0;
  int64_t step_frames = 1;  // frames between trajectory samples
  int64_t styles = 0;
  int64_t phase_dim = 0;    // 0: no phase (the gating reads velocities)

  int64_t trajectory_points() const { return past + 1 + future; }
  int64_t pose_dim() const { return joints * 12; }
  // input
  int64_t trajectory_dim() const { return 4 * trajectory_points(); }
  int64_t input_pose_offset() const { return trajectory_dim(); }
  int64_t input_style_offset() const { return trajectory_dim() + pose_dim(); }
  int64_t input_phase_offset() const { return input_style_offset() + styles; }
  int64_t input_dim() const { return input_phase_offset() + phase_dim; }
  int64_t gating_dim() const { return phase_dim > 0 ? phase_dim : joints * 3; }
  // output
  int64_t output_root_offset() const { return pose_dim(); }
  int64_t output_future_offset() const { return pose_dim() + 3; }
  int64_t output_phase_offset() const { return output_future_offset() + 4 * future; }
  int64_t output_dim() const { return output_phase_offset() + phase_dim; }
  // inside a pose vector
  int64_t pose_rot_offset() const { return joints * 3; }
  int64_t pose_vel_offset() const { return joints * 9; }
};
void to_json(nlohmann::json& j, const FeatureLayout& l);
void from_json(const nlohmann::json& j, FeatureLayout& l);

// Frames between trajectory samples at `fps`: round(sample_seconds · fps), >= 1.
int64_t trajectory_step_frames(const FeatureConfig& config, double fps);

// Per-frame quantities of one clip (at its own frame rate), float32 CPU.
struct ClipFeatures {
  torch::Tensor origin;     // [T, 2] character frame origin (world x, z), cm
  torch::Tensor facing;     // [T, 2] smoothed unit facing direction (world x, z)
  torch::Tensor yaw;        // [T] facing yaw atan2(x, z), radians
  torch::Tensor pose;       // [T, 12J] the pose vector above
};
// Throws funphase::Error naming the clip when it has fewer than 2 frames.
ClipFeatures clip_features(const data::Clip& clip);

// trajectory(t) for every frame: [T, 4·(P+1+F)]; samples beyond the clip
// repeat its edge frames.
torch::Tensor trajectory_features(const ClipFeatures& f, const FeatureLayout& layout);

// Rotation of ground-plane vectors [..., 2] (x, z) by yaw [...] about +Y:
// turn(v, yaw) expresses a character-frame vector in the world; turn(v, −yaw)
// the other way.
torch::Tensor turn(const torch::Tensor& xz, const torch::Tensor& yaw);

// Training pairs of one clip: frames t = 0..T−2. `phase` is [T, phase_dim]
// (undefined when layout.phase_dim == 0); `style` is the one-hot [styles]
// (undefined when styles == 0).
struct FramePairs {
  torch::Tensor input, gating, output;  // [T−1, I], [T−1, G], [T−1, O]
};
FramePairs frame_pairs(const ClipFeatures& f, const FeatureLayout& layout, const torch::Tensor& phase,
                       const torch::Tensor& style);

// A clip's local rotations [T, J, 4] and root positions [T, 3] from
// character-frame pose vectors [T, 12J] and the frames' origins [T, 2] and
// yaws [T] (the inverse of clip_features for rotations and the root).
// The phase update above for phase vectors [N, 2C] at t and t+1: [N, 2C]
// (advance_0, amplitude_0, advance_1, ...).
torch::Tensor phase_update(const torch::Tensor& now, const torch::Tensor& next);
// The next phase vectors from the current ones [N, 2C] and an update
// [N, 2C] (negative amplitudes are clamped to 0).
torch::Tensor apply_phase_update(const torch::Tensor& now, const torch::Tensor& update);

void pose_to_clip(const torch::Tensor& pose, const torch::Tensor& origin, const torch::Tensor& yaw,
                  int64_t joints, torch::Tensor& rotations, torch::Tensor& root_positions);

}  // namespace funphase::control
