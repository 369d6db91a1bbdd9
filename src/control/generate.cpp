#include "funphase/control/generate.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <string>
#include <utility>
#include <vector>

#include <torch/torch.h>

#include "funphase/core/error.h"
#include "funphase/eval/metrics.h"

namespace funphase::control {

namespace {

double wrap(double a) { return std::atan2(std::sin(a), std::cos(a)); }

// (x, z) turned by yaw about +Y (features.h's turn, on doubles).
std::array<double, 2> turn2(double x, double z, double yaw) {
  const double c = std::cos(yaw), s = std::sin(yaw);
  return {c * x + s * z, -s * x + c * z};
}

struct HistoryFrame {
  double x, z, fx, fz;  // world root ground position and facing direction
};

// The style asked for (the controller's first when none is) and its one-hot
// input vector; no style and an undefined vector for a controller without.
struct StyleChoice {
  std::string name;
  torch::Tensor one_hot;  // [styles]
};

StyleChoice choose_style(const ControllerRunInfo& info, const std::string& asked) {
  StyleChoice style{asked, torch::Tensor()};
  if (info.layout.styles > 0) {
    if (style.name.empty()) style.name = info.styles.front();
    auto pos = std::find(info.styles.begin(), info.styles.end(), style.name);
    if (pos == info.styles.end()) {
      std::string known;
      for (const auto& s : info.styles) known += (known.empty() ? "" : ", ") + s;
      throw Error("unknown style '" + style.name + "' (this controller knows " + known + ")");
    }
    style.one_hot = torch::zeros({info.layout.styles});
    style.one_hot[pos - info.styles.begin()] = 1.0;
  } else if (!style.name.empty()) {
    throw Error("style '" + style.name + "' asked for, but this controller was trained without styles");
  }
  return style;
}

// The character while it walks the path, and the frames it has produced.
struct Rollout {
  double ox = 0, oz = 0, yaw = 0;     // world transform of the character frame
  std::vector<HistoryFrame> history;  // one per frame, from frame -P·step
  std::vector<double> predicted;      // the predicted future samples (character frame of the current frame)
  torch::Tensor pose, phase;
  std::vector<torch::Tensor> poses, phases;
  std::vector<float> origins, yaws;
};

Rollout start_rollout(const StartState& start, const FeatureLayout& L, const ControlPath& path) {
  const int64_t P = L.past, F = L.future, step = L.step_frames;
  Rollout r;
  // World transform of the character frame: the path's start, facing along it.
  auto p0 = path.at(0);
  r.ox = p0.x;
  r.oz = p0.z;
  r.yaw = p0.yaw;

  // History of frames -P·step..0 from the start state's past samples
  // (character frame -> world), linearly interpolated between samples.
  auto st = start.trajectory.to(torch::kFloat64).contiguous();
  const double* S = st.data_ptr<double>();
  for (int64_t d = -P * step; d <= 0; ++d) {
    const double u = static_cast<double>(d + P * step) / static_cast<double>(step);  // sample index from the oldest
    const int64_t a = std::min<int64_t>(static_cast<int64_t>(std::floor(u)), P);
    const int64_t b = std::min<int64_t>(a + 1, P);
    const double w = u - static_cast<double>(a);
    double v[4];
    for (int c = 0; c < 4; ++c) v[c] = (1 - w) * S[4 * a + c] + w * S[4 * b + c];
    auto pw = turn2(v[0], v[1], r.yaw);
    auto dw = turn2(v[2], v[3], r.yaw);
    const double n = std::max(1e-8, std::hypot(dw[0], dw[1]));
    r.history.push_back({r.ox + pw[0], r.oz + pw[1], dw[0] / n, dw[1] / n});
  }
  // The predicted future samples (character frame of the current frame).
  r.predicted.resize(static_cast<size_t>(4 * F));
  for (int64_t i = 0; i < 4 * F; ++i) r.predicted[static_cast<size_t>(i)] = S[4 * (P + 1) + i];

  r.pose = start.pose.clone();
  r.phase = start.phase.defined() ? start.phase.clone() : torch::Tensor();
  r.poses.push_back(r.pose);
  if (r.phase.defined()) r.phases.push_back(r.phase);
  r.origins = {static_cast<float>(r.ox), static_cast<float>(r.oz)};
  r.yaws = {static_cast<float>(r.yaw)};
  return r;
}

// The trajectory samples up to the current frame n into traj (character
// frame): the past from the history, then the character itself.
void write_past_trajectory(const Rollout& r, const FeatureLayout& L, int64_t n, std::vector<float>& traj) {
  const int64_t P = L.past, step = L.step_frames;
  // Past: where the character went.
  for (int64_t k = -P; k < 0; ++k) {
    const auto& h = r.history[static_cast<size_t>(n + k * step + P * step)];
    auto pc = turn2(h.x - r.ox, h.z - r.oz, -r.yaw);
    auto dc = turn2(h.fx, h.fz, -r.yaw);
    float* q = &traj[static_cast<size_t>(4 * (k + P))];
    q[0] = static_cast<float>(pc[0]);
    q[1] = static_cast<float>(pc[1]);
    q[2] = static_cast<float>(dc[0]);
    q[3] = static_cast<float>(dc[1]);
  }
  float* now = &traj[static_cast<size_t>(4 * P)];
  now[0] = 0;
  now[1] = 0;
  now[2] = 0;
  now[3] = 1;
}

// The future trajectory samples into traj (character frame).
void write_future_trajectory(const Rollout& r, const FeatureLayout& L, const ControlPath& path,
                             const GenerateOptions& options, double dt, std::vector<float>& traj) {
  const int64_t P = L.past, F = L.future, step = L.step_frames;
  // Future: the prediction blended toward the path ahead.
  double closest_d = 0;
  auto here = path.closest(r.ox, r.oz, &closest_d);
  for (int64_t i = 1; i <= F; ++i) {
    const double tau = static_cast<double>(i * step) * dt;
    auto target = path.at(here.s + here.speed * tau);
    auto tc = turn2(target.x - r.ox, target.z - r.oz, -r.yaw);
    auto tdir = turn2(std::sin(target.yaw), std::cos(target.yaw), -r.yaw);
    const double ratio = static_cast<double>(i) / static_cast<double>(F);
    const double wp = 1.0 - std::pow(1.0 - ratio, options.bias_position);
    const double wd = 1.0 - std::pow(1.0 - ratio, options.bias_direction);
    const double* pr = &r.predicted[static_cast<size_t>(4 * (i - 1))];
    double dx = (1 - wd) * pr[2] + wd * tdir[0], dz = (1 - wd) * pr[3] + wd * tdir[1];
    const double dn = std::max(1e-8, std::hypot(dx, dz));
    float* q = &traj[static_cast<size_t>(4 * (P + i))];
    q[0] = static_cast<float>((1 - wp) * pr[0] + wp * tc[0]);
    q[1] = static_cast<float>((1 - wp) * pr[1] + wp * tc[1]);
    q[2] = static_cast<float>(dx / dn);
    q[3] = static_cast<float>(dz / dn);
  }
}

// Moves the character by the controller's output y for one frame.
void advance_frame(Rollout& r, const FeatureLayout& L, const torch::Tensor& y) {
  const float* Y = y.data_ptr<float>();
  // Root update, then the new state.
  const int64_t ro = L.output_root_offset();
  auto dw = turn2(Y[ro], Y[ro + 1], r.yaw);
  r.ox += dw[0];
  r.oz += dw[1];
  r.yaw = wrap(r.yaw + Y[ro + 2]);
  const int64_t fo = L.output_future_offset();
  for (int64_t i = 0; i < 4 * L.future; ++i) r.predicted[static_cast<size_t>(i)] = Y[fo + i];
  r.pose = y.slice(0, 0, L.pose_dim()).clone();
  if (L.phase_dim > 0) {
    auto update = y.slice(0, L.output_phase_offset(), L.output_phase_offset() + L.phase_dim);
    r.phase = apply_phase_update(r.phase.unsqueeze(0), update.unsqueeze(0)).squeeze(0);
    r.phases.push_back(r.phase);
  }
  r.history.push_back({r.ox, r.oz, std::sin(r.yaw), std::cos(r.yaw)});
  r.poses.push_back(r.pose);
  r.origins.push_back(static_cast<float>(r.ox));
  r.origins.push_back(static_cast<float>(r.oz));
  r.yaws.push_back(static_cast<float>(r.yaw));
}

}  // namespace

torch::Tensor controller_step(TrainedController& controller, const torch::Tensor& input, const torch::Tensor& gating) {
  return controller.net->predict(input, gating);
}

FollowingError following_error(const data::Clip& clip, const ControlPath& path) {
  FollowingError e;
  const int64_t T = clip.num_frames();
  if (T < 2) throw Error(clip.name + ": too short to measure path following");
  auto f = clip_features(clip);
  auto origin = f.origin.to(torch::kFloat64).contiguous();
  auto yaw = f.yaw.to(torch::kFloat64).contiguous();
  const double* o = origin.data_ptr<double>();
  const double* y = yaw.data_ptr<double>();
  double dist_sum = 0, head_sum = 0, target_sum = 0;
  double arc = 0;  // the target's arc length at frame t
  for (int64_t t = 0; t < T; ++t) {
    const auto target = path.at(arc);
    target_sum += std::hypot(o[2 * t] - target.x, o[2 * t + 1] - target.z);
    arc += target.speed / clip.fps;
    double d = 0;
    auto p = path.closest(o[2 * t], o[2 * t + 1], &d);
    dist_sum += d;
    e.max_distance_cm = std::max(e.max_distance_cm, d);
    head_sum += std::abs(wrap(y[t] - p.yaw));
    if (t > 0) e.travelled_cm += std::hypot(o[2 * t] - o[2 * t - 2], o[2 * t + 1] - o[2 * t - 1]);
  }
  e.mean_distance_cm = dist_sum / static_cast<double>(T);
  e.mean_target_distance_cm = target_sum / static_cast<double>(T);
  e.mean_heading_deg = head_sum / static_cast<double>(T) * 180.0 / M_PI;
  e.foot_sliding = std::nan("");
  try {
    auto feet = eval::select_feet(clip.skeleton, eval::auto_foot_patterns(clip));
    auto metric = eval::make_metric("foot_sliding");
    e.foot_sliding = eval::evaluate(*metric, {eval::make_motion(clip, feet)});
  } catch (const Error&) {
    // No foot joints recognised: sliding stays undefined (NaN).
  }
  return e;
}

void GenerateOptions::validate() const {
  for (auto [value, flag] : {std::pair{seconds, "--seconds"}, std::pair{bias_position, "--bias-position"},
                             std::pair{bias_direction, "--bias-direction"}}) {
    if (value > 0 && std::isfinite(value)) continue;
    char got[32];
    std::snprintf(got, sizeof got, "%g", value);
    throw Error(std::string(flag) + " must be a finite number > 0 (got " + got + ")");
  }
}

Generated generate_along_path(TrainedController& controller, const ControlPath& path, const GenerateOptions& options) {
  const auto& info = controller.info;
  const auto& L = info.layout;
  options.validate();
  const int64_t frames = std::max<int64_t>(2, std::llround(options.seconds * info.fps));
  // Style and start state.
  const StyleChoice style = choose_style(info, options.style);
  auto start_it = controller.starts.find(style.name);
  if (start_it == controller.starts.end()) start_it = controller.starts.begin();
  Rollout r = start_rollout(start_it->second, L, path);

  const double dt = 1.0 / info.fps;
  std::vector<float> traj(static_cast<size_t>(4 * L.trajectory_points()));
  for (int64_t n = 0; n + 1 < frames; ++n) {
    write_past_trajectory(r, L, n, traj);
    write_future_trajectory(r, L, path, options, dt, traj);
    std::vector<torch::Tensor> in{torch::from_blob(traj.data(), {L.trajectory_dim()}, torch::kFloat32), r.pose};
    if (L.styles > 0) in.push_back(style.one_hot);
    if (L.phase_dim > 0) in.push_back(r.phase);
    auto x = torch::cat(in, 0);
    auto g = L.phase_dim > 0 ? r.phase : r.pose.slice(0, L.pose_vel_offset(), L.pose_dim());
    advance_frame(r, L, controller.net->predict(x, g).contiguous());
  }

  Generated out;
  auto& clip = out.clip;
  clip.name = "control";
  clip.skeleton = info.skeleton;
  clip.fps = info.fps;
  if (!style.name.empty()) clip.labels["style"] = style.name;
  auto origin_t = torch::tensor(r.origins, torch::kFloat32).view({frames, 2});
  auto yaw_t = torch::tensor(r.yaws, torch::kFloat32);
  pose_to_clip(torch::stack(r.poses, 0), origin_t, yaw_t, L.joints, clip.rotations, clip.root_positions);
  data::validate_clip(clip);
  if (!r.phases.empty()) out.phase = torch::stack(r.phases, 0);
  out.error = following_error(clip, path);
  return out;
}

}  // namespace funphase::control
