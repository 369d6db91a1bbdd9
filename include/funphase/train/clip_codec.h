// Whole clips through a trained model: sliding windows in, periodic
// parameters or decoded motion out. Sequences longer than a window go
// through windows overlapping by half, decoded at any frame rate and blended
// with raised-cosine weights (rotations in 6D then re-orthonormalised, the
// root linearly, both in world space), so there are no seams.
#pragma once

#include <cstdint>
#include <vector>

#include <nlohmann/json_fwd.hpp>
#include <torch/types.h>

#include "funphase/data/clip.h"
#include "funphase/train/run.h"

namespace funphase::train {

// One encoded window: its place in the clip, its canonical frame, its
// periodic parameters (FunPhase; each [C]) or bottleneck latent (Function
// AE; [C, N]).
struct WindowCode {
  int64_t start_frame = 0;     // at the model's frame rate
  double yaw = 0, origin_x = 0, origin_z = 0;  // canonical frame (data/canonical.h)
  torch::Tensor shift, amplitude, frequency, offset;  // FunPhase: each [C]
  torch::Tensor latent;        // [C, N] what the decoder reads
};

struct ClipCode {
  double fps = 0;              // the model's frame rate the windows are counted in
  int64_t frames = 0;          // clip length at that rate
  int64_t window_frames = 0;
  int64_t skeleton = 0;        // index into the run's skeletons
  std::vector<WindowCode> windows;
};

// Raised-cosine blending of windows decoded in their canonical frames into
// one world-space sequence: what decode_clip does with the model's windows,
// shared with other per-window decoders (eval/pca_method.h). Each window's
// root is turned back by its yaw and moved to its origin, and joint 0's
// rotation turned back by its yaw; frames are weighted by
// 0.5 - 0.5 cos(2π (u + e) / (span + 2e)) at u seconds from the window's
// start (e = `edge`, so a window's edges keep a small, non-zero weight) and
// summed. The blend is the weighted mean; float32 on the CPU.
class WindowBlend {
 public:
  // `frames` output frames of `joints` joints; windows lasting `span` seconds
  // (first to last frame).
  WindowBlend(int64_t frames, int64_t joints, double span, double edge);
  // One window: `frames` [n] int64 output frame indices, `u` [n] float64
  // seconds from the window's start, `rot6d` [n, joints, 6] and `root`
  // [n, 3] (cm) float32 in the window's canonical frame (yaw, origin_x,
  // origin_z as data::canonicalize gave them). `root_joint`: rot6d's joint 0
  // is the skeleton's root, so its rotation is turned back too. The
  // arguments are not modified.
  void add(const torch::Tensor& frames, const torch::Tensor& u, torch::Tensor rot6d, torch::Tensor root, double yaw,
           double origin_x, double origin_z, bool root_joint);
  // The weighted means: [frames, joints, 6] (6D, not yet re-orthonormalised:
  // motion::sixd_to_matrix does that) and [frames, 3] cm.
  torch::Tensor rot6d() const;
  torch::Tensor root() const;

 private:
  torch::Tensor rot_, root_, weight_;
  double span_, edge_;
};

// Starts of the windows of `window` frames that cover a clip of `frames`
// frames, overlapping by half (hop = window / 2, at least 1); the last window
// ends at the last frame. {0} when the clip is no longer than one window.
std::vector<int64_t> overlapping_window_starts(int64_t frames, int64_t window);

// Frame rate the run's model works at for `clip` (the dataset's, or the
// clip's own when the dataset kept native rates).
double model_fps(const TrainedModel& trained, const data::Clip& clip);

// Encodes `clip` in windows overlapping by half. With `keyframe_every` > 1
// the encoder sees only the frames whose index (at the model rate) is a
// multiple of it, plus each window's last frame (in-betweening).
ClipCode encode_clip(TrainedModel& trained, const data::Clip& clip, int64_t keyframe_every = 1);

// Decodes `code` at `fps` over the clip's duration for `skeleton` (its
// offsets are used for nothing but the output clip). Joints listed in
// `joints` (indices; empty = all) are decoded; the others are copied from
// `fill` (resampled to `fps`) when given, else set to identity.
data::Clip decode_clip(TrainedModel& trained, const ClipCode& code, const motion::Skeleton& skeleton, double fps,
                       const std::vector<int64_t>& joints = {}, const data::Clip* fill = nullptr);

// Per-frame periodic parameters: for every frame (model rate) a window
// centred on it (edge frames repeated) is encoded. Each tensor is [T, C]
// float32 on the CPU: shift s in cycles, amplitude a, frequency f (cycles per
// latent period, nn/phase_layer.h), offset b. FunPhase runs only (throws
// funphase::Error for a Function AE).
struct PhaseTrack {
  double fps = 0;  // the model's frame rate the T frames are counted in
  torch::Tensor shift, amplitude, frequency, offset;
};
PhaseTrack phase_track(TrainedModel& trained, const data::Clip& clip, int64_t batch_windows = 64);

// Per-frame phase manifold (paper Eq. 2-3): phase_track's parameters as
// (a·sin 2πs, a·cos 2πs) per channel. Returns [T, 2C]. FunPhase runs only.
torch::Tensor phase_manifold(TrainedModel& trained, const data::Clip& clip, int64_t batch_windows = 64);

// phases.json: fps, frames, window_frames, skeleton, and per window its frame
// and parameters; `manifold` ([T, 2C]) is added when defined.
nlohmann::json clip_code_to_json(const ClipCode& code, const torch::Tensor& manifold);
// Throws funphase::InputError naming `source` for a malformed file.
ClipCode clip_code_from_json(const nlohmann::json& json, const std::string& source);

}  // namespace funphase::train
