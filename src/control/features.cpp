#include "funphase/control/features.h"

#include <cmath>

#include <nlohmann/json.hpp>
#include <torch/torch.h>

#include "funphase/core/error.h"
#include "funphase/core/json_reader.h"
#include "funphase/data/canonical.h"
#include "funphase/motion/kinematics.h"
#include "funphase/motion/rotation.h"

namespace funphase::control {
using nlohmann::json;
using torch::indexing::Slice;

void FeatureConfig::validate(const std::string& source) const {
  if (past_samples < 1) throw Error(source + ": past_samples must be >= 1");
  if (future_samples < 1) throw Error(source + ": future_samples must be >= 1");
  if (!(sample_seconds > 0) || !std::isfinite(sample_seconds)) throw Error(source + ": sample_seconds must be > 0");
}

void to_json(json& j, const FeatureConfig& c) {
  j = json{{"past_samples", c.past_samples}, {"future_samples", c.future_samples},
           {"sample_seconds", c.sample_seconds}, {"use_style", c.use_style}};
}

void from_json(const json& j, FeatureConfig& c) {
  JsonObjectReader r(j, "features");
  r.optional("past_samples", c.past_samples);
  r.optional("future_samples", c.future_samples);
  r.optional("sample_seconds", c.sample_seconds);
  r.optional("use_style", c.use_style);
  r.finish();
}

void to_json(json& j, const FeatureLayout& l) {
  j = json{{"joints", l.joints}, {"past", l.past},     {"future", l.future},
           {"step_frames", l.step_frames}, {"styles", l.styles}, {"phase_dim", l.phase_dim}};
}

void from_json(const json& j, FeatureLayout& l) {
  JsonObjectReader r(j, "layout");
  r.required("joints", l.joints);
  r.required("past", l.past);
  r.required("future", l.future);
  r.required("step_frames", l.step_frames);
  r.required("styles", l.styles);
  r.required("phase_dim", l.phase_dim);
  r.finish();
}

int64_t trajectory_step_frames(const FeatureConfig& config, double fps) {
  return std::max<int64_t>(1, std::llround(config.sample_seconds * fps));
}

torch::Tensor turn(const torch::Tensor& xz, const torch::Tensor& yaw) {
  auto c = torch::cos(yaw).unsqueeze(-1), s = torch::sin(yaw).unsqueeze(-1);
  auto x = xz.select(-1, 0).unsqueeze(-1), z = xz.select(-1, 1).unsqueeze(-1);
  return torch::cat({c * x + s * z, -s * x + c * z}, -1);
}

namespace {

torch::Tensor wrap_angle(const torch::Tensor& a) { return torch::atan2(torch::sin(a), torch::cos(a)); }

// Rows idx[t, k] = clamp(t + offsets[k], 0, T - 1).
torch::Tensor clamped_rows(int64_t T, const std::vector<int64_t>& offsets) {
  auto t = torch::arange(T, torch::kInt64).unsqueeze(1);
  auto o = torch::tensor(offsets, torch::kInt64).unsqueeze(0);
  return (t + o).clamp(0, T - 1);
}

}  // namespace

ClipFeatures clip_features(const data::Clip& clip) {
  const int64_t T = clip.num_frames(), J = clip.num_joints();
  if (T < 2) throw Error(clip.name + ": the controller needs clips of at least 2 frames (this one has " +
                         std::to_string(T) + ")");
  auto rotations = clip.rotations.to(torch::kFloat32);
  auto root = clip.root_positions.to(torch::kFloat32);
  auto local = motion::quat_to_matrix(rotations);  // [T, J, 3, 3]
  auto positions = motion::forward_kinematics(local, root, clip.skeleton).positions;  // [T, J, 3]

  auto facing3 = data::facing_directions(positions, rotations.select(1, 0), data::find_facing_joints(clip.skeleton));
  auto facing = facing3.index({Slice(), torch::tensor({0, 2}, torch::kInt64)});  // [T, 2]
  const int64_t r = std::llround(kFacingSmoothSeconds * clip.fps);
  if (r > 0) {
    std::vector<int64_t> offsets;
    for (int64_t k = -r; k <= r; ++k) offsets.push_back(k);
    facing = facing.index({clamped_rows(T, offsets)}).mean(1);  // [T, 2]
  }
  facing = facing / facing.norm(2, -1, true).clamp_min(1e-8);

  ClipFeatures f;
  f.facing = facing;
  f.yaw = torch::atan2(facing.select(1, 0), facing.select(1, 1));
  f.origin = root.index({Slice(), torch::tensor({0, 2}, torch::kInt64)}).contiguous();

  auto neg_yaw = (-f.yaw).unsqueeze(1);  // [T, 1] broadcast over joints
  auto rel = positions.index({Slice(), Slice(), torch::tensor({0, 2}, torch::kInt64)}) - f.origin.unsqueeze(1);
  auto rel_turned = turn(rel, neg_yaw);  // [T, J, 2]
  auto pos = torch::stack({rel_turned.select(2, 0), positions.select(2, 1), rel_turned.select(2, 1)}, 2);

  auto to_char = motion::rotation_about_y(-f.yaw);  // [T, 3, 3]
  auto char_rot = local.clone();
  char_rot.select(1, 0).copy_(torch::matmul(to_char, local.select(1, 0)));
  auto rot6d = motion::matrix_to_6d(char_rot);  // [T, J, 6]

  auto vel = torch::empty_like(positions);
  vel.slice(0, 1, T).copy_((positions.slice(0, 1, T) - positions.slice(0, 0, T - 1)) * clip.fps);
  vel[0] = vel[1];
  auto vel_xz = turn(vel.index({Slice(), Slice(), torch::tensor({0, 2}, torch::kInt64)}), neg_yaw);
  auto vel_char = torch::stack({vel_xz.select(2, 0), vel.select(2, 1), vel_xz.select(2, 1)}, 2);

  f.pose = torch::cat({pos.reshape({T, J * 3}), rot6d.reshape({T, J * 6}), vel_char.reshape({T, J * 3})}, 1)
               .contiguous();
  return f;
}

torch::Tensor trajectory_features(const ClipFeatures& f, const FeatureLayout& layout) {
  const int64_t T = f.origin.size(0);
  std::vector<int64_t> offsets;
  for (int64_t k = -layout.past; k <= layout.future; ++k) offsets.push_back(k * layout.step_frames);
  auto idx = clamped_rows(T, offsets);                          // [T, N]
  auto neg_yaw = (-f.yaw).unsqueeze(1);                         // [T, 1]
  auto pts = turn(f.origin.index({idx}) - f.origin.unsqueeze(1), neg_yaw);  // [T, N, 2]
  auto dirs = turn(f.facing.index({idx}), neg_yaw);             // [T, N, 2]
  return torch::cat({pts, dirs}, 2).reshape({T, -1}).contiguous();
}

FramePairs frame_pairs(const ClipFeatures& f, const FeatureLayout& layout, const torch::Tensor& phase,
                       const torch::Tensor& style) {
  const int64_t T = f.origin.size(0), n = T - 1;
  TORCH_CHECK(f.pose.size(1) == layout.pose_dim(), "frame_pairs: pose has ", f.pose.size(1), " values, layout wants ",
              layout.pose_dim());
  auto traj = trajectory_features(f, layout);
  auto now = Slice(0, n), next = Slice(1, T);
  std::vector<torch::Tensor> in{traj.index({now}), f.pose.index({now})};
  if (layout.styles > 0) in.push_back(style.to(torch::kFloat32).view({1, layout.styles}).expand({n, layout.styles}));
  FramePairs p;
  if (layout.phase_dim > 0) {
    TORCH_CHECK(phase.defined() && phase.size(0) == T && phase.size(1) == layout.phase_dim,
                "frame_pairs: phase must be [", T, ", ", layout.phase_dim, "]");
    p.gating = phase.index({now}).to(torch::kFloat32);
    in.push_back(p.gating);
  }
  p.input = torch::cat(in, 1);
  if (layout.phase_dim == 0) {
    p.gating = f.pose.index({now, Slice(layout.pose_vel_offset(), layout.pose_dim())});
  }
  auto disp = turn(f.origin.index({next}) - f.origin.index({now}), -f.yaw.index({now}));
  auto dyaw = wrap_angle(f.yaw.index({next}) - f.yaw.index({now})).unsqueeze(1);
  std::vector<torch::Tensor> out{f.pose.index({next}), disp, dyaw,
                                 traj.index({next, Slice(4 * (layout.past + 1), torch::indexing::None)})};
  if (layout.phase_dim > 0) {
    auto ph = phase.to(torch::kFloat32);
    out.push_back(phase_update(ph.index({now}), ph.index({next})));
  }
  p.output = torch::cat(out, 1).contiguous();
  return p;
}

torch::Tensor phase_update(const torch::Tensor& now, const torch::Tensor& next) {
  TORCH_CHECK(now.size(-1) % 2 == 0, "phase_update: phase vectors must hold (sin, cos) pairs");
  auto a = now.reshape({now.size(0), -1, 2}), b = next.reshape({next.size(0), -1, 2});
  auto angle_a = torch::atan2(a.select(2, 0), a.select(2, 1)), angle_b = torch::atan2(b.select(2, 0), b.select(2, 1));
  auto advance = wrap_angle(angle_b - angle_a);
  auto amplitude = b.norm(2, 2);
  return torch::stack({advance, amplitude}, 2).reshape({now.size(0), -1});
}

torch::Tensor apply_phase_update(const torch::Tensor& now, const torch::Tensor& update) {
  auto a = now.reshape({now.size(0), -1, 2}), u = update.reshape({update.size(0), -1, 2});
  auto angle = torch::atan2(a.select(2, 0), a.select(2, 1)) + u.select(2, 0);
  auto amplitude = u.select(2, 1).clamp_min(0);
  return torch::stack({amplitude * torch::sin(angle), amplitude * torch::cos(angle)}, 2).reshape({now.size(0), -1});
}

void pose_to_clip(const torch::Tensor& pose, const torch::Tensor& origin, const torch::Tensor& yaw, int64_t joints,
                  torch::Tensor& rotations, torch::Tensor& root_positions) {
  const int64_t N = pose.size(0), J = joints;
  auto rot6d = pose.slice(1, J * 3, J * 9).reshape({N, J, 6});
  auto m = motion::sixd_to_matrix(rot6d).clone();  // [N, J, 3, 3]
  m.select(1, 0).copy_(torch::matmul(motion::rotation_about_y(yaw), m.select(1, 0)));
  rotations = motion::matrix_to_quat(m).contiguous();
  auto p0 = pose.slice(1, 0, 3);  // root joint in the character frame
  auto xz = origin + turn(p0.index({Slice(), torch::tensor({0, 2}, torch::kInt64)}), yaw);
  root_positions = torch::stack({xz.select(1, 0), p0.select(1, 1), xz.select(1, 1)}, 1).contiguous();
}

}  // namespace funphase::control
