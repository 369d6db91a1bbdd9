// Autoregressive generation along a path (the PFNN / MANN control loop):
// each frame the trajectory input's future samples are the network's own
// prediction from the previous frame blended toward the user's target (the
// path ahead of the character at its speed), the past samples are where the
// character really went; the predicted pose, phase update and root update
// become the next frame's state.
#pragma once

#include <cstdint>
#include <string>

#include "funphase/control/controller_run.h"
#include "funphase/control/path.h"
#include "funphase/data/clip.h"

namespace funphase::control {

struct GenerateOptions {
  double seconds = 10;       // length of the motion, > 0
  std::string style;         // one of the run's styles; "" = its first
  // Blend of the predicted future toward the target (PFNN): sample i of F
  // takes weight 1 − (1 − i/F)^bias of the target, so the last sample is the
  // target and a larger bias (> 0) hands the near samples to it too. PFNN's
  // defaults; its "responsive" mode is 2 and 5.
  double bias_position = 0.75;
  double bias_direction = 1.25;

  // Throws funphase::Error naming the flag (--seconds, --bias-position,
  // --bias-direction) of the first value that is not a finite number > 0.
  void validate() const;
};

struct FollowingError {
  double mean_distance_cm = 0;   // mean over frames of the root's ground distance to the path
  double max_distance_cm = 0;
  double mean_heading_deg = 0;   // mean |facing − path tangent at the closest point|
  double foot_sliding = 0;       // eval's foot_sliding (docs/metrics.md), NaN when no feet are found
  double travelled_cm = 0;       // length of the root's ground track
  // Mean over frames of the root's ground distance to where the path's
  // schedule puts the target at that frame (start of the path at frame 0,
  // moving at the waypoints' speeds): unlike the distance to the path, it
  // grows when the character lags behind or stands still on the path.
  double mean_target_distance_cm = 0;
};

struct Generated {
  data::Clip clip;                // at the run's fps, the run's skeleton
  torch::Tensor phase;            // [N, phase_dim] the phase vectors used (undefined without phase)
  FollowingError error;
};

// Generates round(seconds · fps) frames starting at the path's start, facing
// its first segment. Throws funphase::Error for an unknown style or a bad
// option.
Generated generate_along_path(TrainedController& controller, const ControlPath& path, const GenerateOptions& options);

// Following error of `clip` against `path` (frame-wise, as above).
FollowingError following_error(const data::Clip& clip, const ControlPath& path);

// One step of the network from raw vectors: input [I], gating [G] -> output
// [O] (what the benchmark times).
torch::Tensor controller_step(TrainedController& controller, const torch::Tensor& input, const torch::Tensor& gating);

}  // namespace funphase::control
