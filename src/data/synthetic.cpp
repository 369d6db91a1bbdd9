// Kinematic gait synthesis (synthetic.h): foot and pelvis paths as
// closed-form functions of the gait cycle, legs solved by two-bone inverse
// kinematics, rotations converted to quaternions with the motion module.
#include "funphase/data/synthetic.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <limits>
#include <string>
#include <vector>

#include <torch/torch.h>

#include "funphase/core/error.h"
#include "funphase/motion/rotation.h"

namespace funphase::data {
namespace {

std::string decimal(double value) {
  char buffer[40];
  std::snprintf(buffer, sizeof buffer, "%.17g", value);
  return buffer;
}

constexpr double kTwoPi = 2.0 * M_PI;

// Cosine ease from 0 to 1 over x in [0, 1], flat at both ends.
double ease(double x) { return 0.5 * (1.0 - std::cos(M_PI * std::clamp(x, 0.0, 1.0))); }
double smoothstep(double x) {
  x = std::clamp(x, 0.0, 1.0);
  return x * x * (3.0 - 2.0 * x);
}

// Joint indices of synthetic_biped(), looked up once by name so the angle
// code reads by joint and cannot drift from the skeleton.
struct BipedJoints {
  int64_t hips, spine, chest, neck, head;
  std::array<int64_t, 2> shoulder, arm, forearm, hand, up_leg, leg, foot, toe;  // [left, right]

  explicit BipedJoints(const motion::Skeleton& s) {
    auto at = [&s](const std::string& name) {
      const int64_t j = s.index_of(name);
      TORCH_CHECK(j >= 0, "synthetic biped lacks joint ", name);
      return j;
    };
    hips = at("Hips");
    spine = at("Spine");
    chest = at("Chest");
    neck = at("Neck");
    head = at("Head");
    const char* sides[2] = {"Left", "Right"};
    for (size_t i = 0; i < 2; ++i) {
      const std::string p = sides[i];
      shoulder[i] = at(p + "Shoulder");
      arm[i] = at(p + "Arm");
      forearm[i] = at(p + "ForeArm");
      hand[i] = at(p + "Hand");
      up_leg[i] = at(p + "UpLeg");
      leg[i] = at(p + "Leg");
      foot[i] = at(p + "Foot");
      toe[i] = at(p + "Toe");
    }
  }
};

// Leg dimensions read from the skeleton, cm.
struct LegGeometry {
  std::array<motion::Vec3, 2> hip_offset;  // hip joint from Hips, [left, right]
  double thigh, shin;                      // bone lengths
  double ankle_height;                     // ankle above the sole with the foot flat
  double ball_forward;                     // ball (toe joint) ahead of the ankle
  double heel_back = 3.0;                  // heel behind the ankle (no joint there)

  LegGeometry(const motion::Skeleton& s, const BipedJoints& b) {
    auto length = [&s](int64_t j) {
      const motion::Vec3& o = s.offsets[static_cast<size_t>(j)];
      return std::sqrt(o[0] * o[0] + o[1] * o[1] + o[2] * o[2]);
    };
    for (size_t i = 0; i < 2; ++i) hip_offset[i] = s.offsets[static_cast<size_t>(b.up_leg[i])];
    thigh = length(b.leg[0]);
    shin = length(b.foot[0]);
    ankle_height = -s.offsets[static_cast<size_t>(b.toe[0])][1];
    ball_forward = s.offsets[static_cast<size_t>(b.toe[0])][2];
  }
};

// Euler angles (z, x, y) of one joint in the skeleton's "ZXY" order.
struct Euler {
  double z = 0.0, x = 0.0, y = 0.0;
};

// Where one foot is at cycle fraction u (0 = heel strike), in the frame
// that rides along the root's ground track: `forward` of the root along the
// heading and `height` above the ground, of the ankle; `pitch` of the foot
// (positive tips the toe down); `toe_bend` of the toe joint.
struct FootPlan {
  double forward, height, pitch, toe_bend;
  bool planted;  // on the ground (stance)
};

// Stance: the foot is fixed in the world while the root passes over it; it
// rolls over the heel (first 15 %), lies flat, then rolls over the ball
// (second half). Swing: the foot goes from its toe-off to its next
// heel-strike pose, lifted in between, the lift peaking early (at about 30 %
// of the swing) as in human gait.
FootPlan plan_foot(const GaitStyle& g, const LegGeometry& leg, double u) {
  const double beta = g.duty_factor;
  const double stance_length = g.speed_cm_s * beta / g.stride_hz;  // root travel while the foot is down
  // Feet land a little closer than they leave: humans plant ahead of the
  // hip by less than they push off behind it.
  const double centre = -0.12 * stance_length;
  auto stance = [&](double q) {
    const double flat = centre + stance_length * (0.5 - q);  // ankle position if the foot were flat
    FootPlan plan{flat, leg.ankle_height, 0.0, 0.0, true};
    if (q < 0.15) {
      const double p = -g.heel_strike_rad * (1.0 - ease(q / 0.15));  // pivot on the heel
      plan.pitch = p;
      plan.height = leg.ankle_height * std::cos(p) - leg.heel_back * std::sin(p);
      plan.forward = flat - leg.heel_back + leg.ankle_height * std::sin(p) + leg.heel_back * std::cos(p);
    } else if (q > 0.5) {
      const double p = g.toe_off_rad * ease((q - 0.5) / 0.5);  // pivot on the ball
      plan.pitch = p;
      plan.toe_bend = -p;  // the toes stay flat on the ground
      plan.height = leg.ankle_height * std::cos(p) + leg.ball_forward * std::sin(p);
      plan.forward = flat + leg.ball_forward + leg.ankle_height * std::sin(p) - leg.ball_forward * std::cos(p);
    }
    return plan;
  };
  if (u < beta) return stance(u / beta);
  const double s = (u - beta) / (1.0 - beta);
  const FootPlan off = stance(1.0);
  const FootPlan strike = stance(0.0);
  const double track_travel = stance_length * (1.0 - beta) / beta;  // root travel during the swing
  const double lift = leg.shin * (1.0 - std::cos(g.knee_lift_rad));
  // Cubic Hermite in the track frame: the foot leaves at the root's speed
  // (no backward drag behind the body) and lands at rest in the world.
  const double s2 = s * s, s3 = s2 * s;
  FootPlan plan;
  plan.planted = false;
  plan.forward = (-2 * s3 + 3 * s2) * (strike.forward - off.forward) + off.forward - (s3 - s2) * track_travel;
  const double raise = std::sin(M_PI * std::pow(s, 0.6));
  plan.height = off.height + (strike.height - off.height) * smoothstep(s) + lift * raise * raise;
  const double turn = ease(1.6 * s);  // the foot comes up to its landing pose early in the swing
  plan.pitch = off.pitch + (strike.pitch - off.pitch) * turn;
  plan.toe_bend = off.toe_bend * (1.0 - turn);
  return plan;
}

// The pose of the root at left-leg cycle fraction u, in the heading frame.
struct PelvisPlan {
  double lateral, bounce, roll, yaw;
};

// thigh_forward: the cycle fraction where the left thigh's fundamental
// (its stride_hz component) peaks, i.e. the thigh is furthest forward.
PelvisPlan plan_pelvis(const GaitStyle& g, double u, double thigh_forward) {
  const double beta = g.duty_factor;
  PelvisPlan p;
  p.lateral = g.hip_sway_cm * std::cos(kTwoPi * (u - beta / 2.0));  // toward the stance foot (+X = left)
  p.bounce = g.bounce_cm * std::cos(2.0 * kTwoPi * (u - beta / 2.0) + g.bounce_phase_rad);
  p.roll = -g.pelvis_tilt_rad * std::cos(kTwoPi * (u - (1.0 + beta) / 2.0));  // swing-side hip drops
  p.yaw = -g.pelvis_twist_rad * std::cos(kTwoPi * (u - thigh_forward));       // the forward leg's hip leads
  return p;
}

// Pelvis rotation Rz(roll) * Ry(yaw) applied to v.
motion::Vec3 rotate_pelvis(const PelvisPlan& p, const motion::Vec3& v) {
  const double cy = std::cos(p.yaw), sy = std::sin(p.yaw), cr = std::cos(p.roll), sr = std::sin(p.roll);
  const double x = cy * v[0] + sy * v[2], y = v[1], z = -sy * v[0] + cy * v[2];
  return {cr * x - sr * y, sr * x + cr * y, z};
}

// Ankle target minus hip joint, heading frame, for a root at height
// root_height above the ground.
motion::Vec3 hip_to_ankle(const FootPlan& foot, const PelvisPlan& pelvis, const motion::Vec3& hip_offset,
                          double root_height) {
  const motion::Vec3 hip = rotate_pelvis(pelvis, hip_offset);
  // Feet stay on the line under the hips' rest position while the root sways.
  return {hip_offset[0] - pelvis.lateral - hip[0], foot.height - root_height - hip[1], foot.forward - hip[2]};
}

// Upper body at left-leg cycle fraction u (legs are solved separately).
void pose_upper_body(const GaitStyle& g, const BipedJoints& b, const PelvisPlan& pelvis, double u,
                     double thigh_forward, std::vector<Euler>& pose) {
  for (size_t i = 0; i < 2; ++i) {
    const double side_sign = i == 0 ? 1.0 : -1.0;
    // Arms swing opposite to the leg of their side; elbows bend more in front.
    const double leg_forward = std::cos(kTwoPi * (u + 0.5 * static_cast<double>(i) - thigh_forward));
    pose[b.shoulder[i]] = {0.0, 0.0, 0.0};
    pose[b.arm[i]] = {side_sign * 0.12, g.arm_swing_rad * leg_forward, 0.0};
    pose[b.forearm[i]] = {0.0, -(g.elbow_bend_rad + 0.4 * g.arm_swing_rad * (1.0 - leg_forward)), 0.0};
    pose[b.hand[i]] = {0.0, 0.0, 0.0};
  }
  // The thorax turns against the pelvis; the head looks ahead over the lean.
  pose[b.hips] = {pelvis.roll, 0.0, pelvis.yaw};
  pose[b.spine] = {0.0, 0.5 * g.lean_rad, -0.6 * pelvis.yaw};
  pose[b.chest] = {0.0, 0.5 * g.lean_rad, -0.6 * pelvis.yaw};
  pose[b.neck] = {0.0, -0.4 * g.lean_rad, 0.0};
  pose[b.head] = {0.0, -0.3 * g.lean_rad, 0.0};
}

// Two-bone inverse kinematics of one leg for the hip-to-ankle vector v
// (heading frame). The thigh's rotation there is Rz(roll) * Rx(-thigh_pitch):
// Rz(roll) * Rx(-pitch) turns the rest direction (0, -1, 0) onto v, and the
// thigh leans thigh_ahead further forward so the knee bends forward. Out of
// reach, the leg stretches straight toward the target.
struct LegSolution {
  double roll, thigh_pitch, knee_flexion;
};

LegSolution solve_leg(const LegGeometry& leg, const motion::Vec3& v) {
  const double a = leg.thigh, b = leg.shin;
  const double reach = std::sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
  const double d = std::clamp(reach, std::abs(a - b) + 1e-3, 0.9999 * (a + b));
  const double pitch = std::asin(std::clamp(v[2] / std::max(reach, 1e-9), -1.0, 1.0));
  const double thigh_ahead = std::acos(std::clamp((a * a + d * d - b * b) / (2 * a * d), -1.0, 1.0));
  const double knee = M_PI - std::acos(std::clamp((a * a + b * b - d * d) / (2 * a * b), -1.0, 1.0));
  return {std::atan2(v[0], -v[1]), pitch + thigh_ahead, knee};
}

// The highest root base (root height minus bounce) at which both legs reach
// their planted feet at every sampled cycle fraction (0.5 % to spare).
double highest_root_base(const GaitStyle& g, const LegGeometry& leg, double thigh_forward) {
  const double max_reach = 0.995 * (leg.thigh + leg.shin);
  double base = std::numeric_limits<double>::infinity();
  constexpr int kSamples = 720;
  for (int k = 0; k < kSamples; ++k) {
    const double u = static_cast<double>(k) / kSamples;
    const PelvisPlan pelvis = plan_pelvis(g, u, thigh_forward);
    for (size_t i = 0; i < 2; ++i) {
      double ui = u + 0.5 * static_cast<double>(i);
      const FootPlan foot = plan_foot(g, leg, ui - std::floor(ui));
      if (!foot.planted) continue;
      const motion::Vec3 v = hip_to_ankle(foot, pelvis, leg.hip_offset[i], pelvis.bounce);
      base = std::min(base, v[1] + std::sqrt(std::max(0.0, max_reach * max_reach - v[0] * v[0] - v[2] * v[2])));
    }
  }
  return base;
}

// Where the left thigh's fundamental peaks (cycle fraction), from one cycle
// of the left leg's IK at the given root base.
double thigh_forward_fraction(const GaitStyle& g, const LegGeometry& leg, double root_base, double thigh_forward) {
  double c = 0.0, s = 0.0;
  constexpr int kSamples = 256;
  for (int k = 0; k < kSamples; ++k) {
    const double u = static_cast<double>(k) / kSamples;
    const PelvisPlan pelvis = plan_pelvis(g, u, thigh_forward);
    const FootPlan foot = plan_foot(g, leg, u);
    const double pitch =
        solve_leg(leg, hip_to_ankle(foot, pelvis, leg.hip_offset[0], root_base + pelvis.bounce)).thigh_pitch;
    c += pitch * std::cos(kTwoPi * u);
    s += pitch * std::sin(kTwoPi * u);
  }
  return std::atan2(s, c) / kTwoPi;
}

// Frames of a clip of `seconds` at `fps`, after checking the arguments.
int64_t checked_frame_count(const GaitStyle& style, double seconds, double fps, double heading_rad) {
  validate_gait_style(style);
  if (!std::isfinite(seconds) || seconds <= 0.0) throw Error("synthesize_gait: seconds must be > 0 and finite");
  if (!std::isfinite(fps) || fps <= 0.0) throw Error("synthesize_gait: fps must be > 0 and finite");
  if (!std::isfinite(heading_rad)) throw Error("synthesize_gait: heading_rad is not finite");
  const double frames_real = std::round(seconds * fps);
  if (frames_real < 2.0 || frames_real > 1e7) {
    throw Error("synthesize_gait: seconds * fps = " + std::to_string(seconds * fps) +
                " frames; need between 2 and 1e7");
  }
  return static_cast<int64_t>(frames_real);
}

// What stays fixed over one synthesized clip: the style and skeleton, what
// the seed drew, and the root height and thigh timing fitted to the legs.
struct GaitPlan {
  const GaitStyle& style;
  const BipedJoints biped;
  const LegGeometry leg;
  const double fps;
  double cycle0 = 0.0;  // left-leg cycle fraction at t = 0
  double start_x = 0.0, start_z = 0.0;
  std::vector<Euler> quirk;  // per joint, added to every frame's pose
  double thigh_forward = 0.0, root_base = 0.0;

  GaitPlan(const GaitStyle& gait, const motion::Skeleton& skeleton, double frame_rate, uint64_t seed)
      : style(gait), biped(skeleton), leg(skeleton, biped), fps(frame_rate) {
    const BipedJoints& b = biped;
    SplitMix64 random(seed);
    cycle0 = random.uniform();
    start_x = random.uniform(-100.0, 100.0);
    start_z = random.uniform(-100.0, 100.0);
    // An actor's idiosyncrasy: constant offsets up to 2 degrees on the upper
    // body (constant, so no frequency content is added; the legs are left
    // exact so the feet stay planted).
    quirk.resize(static_cast<size_t>(skeleton.num_joints()));
    const double quirk_max = 2.0 * M_PI / 180.0;
    for (int64_t j : {b.spine, b.chest, b.neck, b.head, b.shoulder[0], b.shoulder[1], b.arm[0], b.arm[1],
                      b.forearm[0], b.forearm[1], b.hand[0], b.hand[1]}) {
      quirk[j] = {random.uniform(-quirk_max, quirk_max), random.uniform(-quirk_max, quirk_max),
                  random.uniform(-quirk_max, quirk_max)};
    }
    fit_root();
  }

  // Cycle fraction of frame t, `shift` cycles after the left leg's.
  double cycle_at(int64_t t, double shift) const {
    const double u = style.stride_hz * static_cast<double>(t) / fps + cycle0 + shift;
    return u - std::floor(u);
  }

 private:
  // The root is as high as lets both legs reach their planted feet, less
  // the crouch asked for by knee_bend_rad; a swing foot out of reach would
  // only be lifted a little less. The pelvis twist and the arms follow the
  // thigh's fundamental, which depends (weakly) on the root height and the
  // pelvis: start from a triangle wave's peak, measure it once on the IK legs.
  void fit_root() {
    thigh_forward = (style.duty_factor - 0.5) / 2.0;
    root_base = highest_root_base(style, leg, thigh_forward);
    thigh_forward = thigh_forward_fraction(style, leg, root_base, thigh_forward);
    root_base = highest_root_base(style, leg, thigh_forward);
    const double a = leg.thigh, s = leg.shin;
    root_base -= (a + s) - std::sqrt(a * a + s * s + 2 * a * s * std::cos(style.knee_bend_rad));
  }
};

// Both legs of frame t by inverse kinematics: knee, foot and toe into pose;
// the solutions also give the thighs' heading-frame rotations.
std::array<LegSolution, 2> pose_legs(const GaitPlan& plan, int64_t t, const PelvisPlan& pelvis, double root_height,
                                     std::vector<Euler>& pose) {
  const BipedJoints& b = plan.biped;
  std::array<LegSolution, 2> legs{};
  for (size_t i = 0; i < 2; ++i) {
    const FootPlan foot = plan_foot(plan.style, plan.leg, plan.cycle_at(t, 0.5 * static_cast<double>(i)));
    const motion::Vec3 v = hip_to_ankle(foot, pelvis, plan.leg.hip_offset[i], root_height);
    const LegSolution ik = solve_leg(plan.leg, v);
    pose[b.leg[i]] = {0.0, ik.knee_flexion, 0.0};
    // The foot keeps its planned pitch in the leg's plane, toes turned out a little.
    const double toe_out = (i == 0 ? 1.0 : -1.0) * 0.06;
    pose[b.foot[i]] = {0.0, ik.thigh_pitch - ik.knee_flexion + foot.pitch, toe_out};
    pose[b.toe[i]] = {0.0, foot.toe_bend, 0.0};
    legs[i] = ik;
  }
  return legs;
}

// Every frame of the clip, float64.
struct GaitFrames {
  torch::Tensor angles;  // [T, J, 3] Euler angles (z, x, y); the thighs' are replaced by `thighs`
  torch::Tensor thighs;  // [T, 2, 3] heading-frame thigh rotations
  torch::Tensor root;    // [T, 3] world root positions
};

GaitFrames sample_frames(const GaitPlan& plan, int64_t frames, int64_t joints, double heading_rad) {
  const GaitStyle& style = plan.style;
  const double forward_x = std::sin(heading_rad), forward_z = std::cos(heading_rad);
  const double left_x = std::cos(heading_rad), left_z = -std::sin(heading_rad);
  GaitFrames out;
  out.angles = torch::empty({frames, joints, 3}, torch::kFloat64);
  out.thighs = torch::empty({frames, 2, 3}, torch::kFloat64);
  out.root = torch::empty({frames, 3}, torch::kFloat64);
  auto angle_acc = out.angles.accessor<double, 3>();
  auto thigh_acc = out.thighs.accessor<double, 3>();
  auto root_acc = out.root.accessor<double, 2>();
  std::vector<Euler> pose(static_cast<size_t>(joints));
  for (int64_t t = 0; t < frames; ++t) {
    const double u = plan.cycle_at(t, 0.0);
    const PelvisPlan pelvis = plan_pelvis(style, u, plan.thigh_forward);
    const double root_height = plan.root_base + pelvis.bounce;
    pose_upper_body(style, plan.biped, pelvis, u, plan.thigh_forward, pose);
    const std::array<LegSolution, 2> legs = pose_legs(plan, t, pelvis, root_height, pose);
    for (size_t i = 0; i < 2; ++i) {
      thigh_acc[t][i][0] = legs[i].roll;
      thigh_acc[t][i][1] = -legs[i].thigh_pitch;
      thigh_acc[t][i][2] = 0.0;
    }
    for (int64_t j = 0; j < joints; ++j) {
      angle_acc[t][j][0] = pose[j].z + plan.quirk[j].z;
      angle_acc[t][j][1] = pose[j].x + plan.quirk[j].x;
      angle_acc[t][j][2] = pose[j].y + plan.quirk[j].y;
    }
    const double along = style.speed_cm_s * static_cast<double>(t) / plan.fps;
    root_acc[t][0] = plan.start_x + along * forward_x + pelvis.lateral * left_x;
    root_acc[t][1] = root_height;
    root_acc[t][2] = plan.start_z + along * forward_z + pelvis.lateral * left_z;
  }
  return out;
}

// Local joint rotation matrices [T, J, 3, 3] of the sampled frames.
torch::Tensor local_joint_rotations(const GaitFrames& f, const BipedJoints& b, double heading_rad) {
  torch::Tensor local = motion::euler_to_matrix(f.angles, "ZXY");
  // Thighs relative to the pelvis: L_thigh = R_pelvis^T * G_thigh.
  torch::Tensor pelvis_transposed = local.select(1, b.hips).transpose(-1, -2);
  torch::Tensor thigh_global = motion::euler_to_matrix(f.thighs, "ZXY");
  for (size_t i = 0; i < 2; ++i) {
    local.select(1, b.up_leg[i]).copy_(torch::matmul(pelvis_transposed, thigh_global.select(1, static_cast<int64_t>(i))));
  }
  // The heading turns the whole body: it is composed in front of the pelvis.
  torch::Tensor heading = motion::rotation_about_y(torch::tensor(heading_rad, torch::kFloat64));
  local.select(1, b.hips).copy_(torch::matmul(heading, local.select(1, b.hips)));
  return local;
}

}  // namespace

Clip synthesize_gait(const GaitStyle& style, double seconds, double fps, uint64_t seed, double heading_rad) {
  const int64_t frames = checked_frame_count(style, seconds, fps, heading_rad);

  Clip clip;
  clip.skeleton = synthetic_biped();
  clip.fps = fps;
  const GaitPlan plan(style, clip.skeleton, fps, seed);
  const GaitFrames sampled = sample_frames(plan, frames, clip.skeleton.num_joints(), heading_rad);
  torch::Tensor local = local_joint_rotations(sampled, plan.biped, heading_rad);

  clip.rotations = motion::quat_normalize(motion::matrix_to_quat(local)).to(torch::kFloat32).contiguous();
  clip.root_positions = sampled.root.to(torch::kFloat32).contiguous();
  clip.name = "synthetic_" + style.name;
  clip.labels["style"] = style.name;
  clip.labels["stride_hz"] = decimal(style.stride_hz);
  clip.labels["speed_cm_s"] = decimal(style.speed_cm_s);
  clip.labels["heading_rad"] = decimal(heading_rad);
  return clip;
}

}  // namespace funphase::data
