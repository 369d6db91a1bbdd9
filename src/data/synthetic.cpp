// Kinematic gait synthesis (synthetic.h): joint angles as closed-form
// functions of the gait phase, converted to quaternions with the motion
// module, then placed on the ground with forward kinematics.
#include "funphase/data/synthetic.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include <torch/torch.h>

#include "funphase/core/error.h"
#include "funphase/motion/kinematics.h"
#include "funphase/motion/rotation.h"

namespace funphase::data {
namespace {

// SplitMix64: a tiny generator whose output is the same on every platform
// (std::uniform_real_distribution is not specified bit for bit).
class Random {
 public:
  explicit Random(uint64_t seed) : state_(seed) {}
  uint64_t next() {
    uint64_t z = (state_ += 0x9E3779B97F4A7C15ULL);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
    return z ^ (z >> 31);
  }
  // Uniform in [0, 1).
  double uniform() { return static_cast<double>(next() >> 11) * 0x1.0p-53; }
  double uniform(double low, double high) { return low + (high - low) * uniform(); }

 private:
  uint64_t state_;
};

uint64_t mix_seed(uint64_t a, uint64_t b) { return Random(a * 0x100000001B3ULL ^ (b + 0x632BE59BD9B4E019ULL)).next(); }

std::string decimal(double value) {
  char buffer[40];
  std::snprintf(buffer, sizeof buffer, "%.17g", value);
  return buffer;
}

// Smooth one-per-cycle pulse in [0, 1], peak 1 at phase == center, about a
// third of the cycle wide at half height.
double pulse(double phase, double center) { return std::pow(0.5 * (1.0 + std::cos(phase - center)), 3); }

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

// Euler angles (z, x, y) of one joint in the skeleton's "ZXY" order.
struct Euler {
  double z = 0.0, x = 0.0, y = 0.0;
};

// Sets the local angles of every joint at gait phase `phase` (left leg).
// Axis signs (Y up, facing +Z, left = +X): a limb pointing down swings
// forward under a NEGATIVE X rotation; a bone pointing up leans forward under
// a positive one; a positive Y rotation turns +X (the left side) backward.
void pose_at_phase(const GaitStyle& g, const BipedJoints& b, double phase, std::vector<Euler>& pose) {
  // Left leg, then right half a cycle behind; side_sign mirrors X-side motions.
  for (size_t i = 0; i < 2; ++i) {
    const double psi = phase + (i == 0 ? 0.0 : M_PI);
    const double side_sign = i == 0 ? 1.0 : -1.0;
    // Swing runs over cos(psi) > 0 (the thigh moves forward); mid-swing at psi = 0.
    const double hip_flexion = g.hip_swing_rad * std::sin(psi) + 0.5 * g.knee_bend_rad +
                               0.25 * g.knee_lift_rad * pulse(psi, M_PI / 8);
    const double knee_flexion = g.knee_bend_rad + g.knee_lift_rad * pulse(psi, -M_PI / 4);
    const double push_off = 0.25 * pulse(psi, -M_PI / 2);
    const double pelvis_roll = -g.pelvis_tilt_rad * std::cos(phase);
    pose[b.up_leg[i]] = {side_sign * 0.03 - pelvis_roll, -hip_flexion, side_sign * 0.06};
    pose[b.leg[i]] = {0.0, knee_flexion, 0.0};
    // Keep the sole about parallel to the ground; plantarflex at push-off
    // (a positive X rotation tips the toe down) and let the toes bend back.
    pose[b.foot[i]] = {0.0, hip_flexion - knee_flexion + push_off, 0.0};
    pose[b.toe[i]] = {0.0, -push_off, 0.0};

    // Arms swing opposite to the leg of their side; elbows bend more in front.
    const double arm_flexion = -g.arm_swing_rad * std::sin(psi);
    pose[b.shoulder[i]] = {0.0, 0.0, 0.0};
    pose[b.arm[i]] = {side_sign * 0.12, -arm_flexion, 0.0};
    pose[b.forearm[i]] = {0.0, -(g.elbow_bend_rad + 0.4 * g.arm_swing_rad * (1.0 + std::sin(psi))), 0.0};
    pose[b.hand[i]] = {0.0, 0.0, 0.0};
  }
  // The pelvis yaws with the forward leg; the thorax turns the other way.
  const double pelvis_yaw = -g.pelvis_twist_rad * std::sin(phase);
  pose[b.hips] = {-g.pelvis_tilt_rad * std::cos(phase), 0.0, pelvis_yaw};
  pose[b.spine] = {0.0, 0.5 * g.lean_rad, -0.6 * pelvis_yaw};
  pose[b.chest] = {0.0, 0.5 * g.lean_rad, -0.6 * pelvis_yaw};
  pose[b.neck] = {0.0, -0.4 * g.lean_rad, 0.0};
  pose[b.head] = {0.0, -0.3 * g.lean_rad, 0.0};
}

// Lowest sole point per frame [T]: heel (under the ankle), ball (toe joint)
// and tip (toe end site) of both feet.
torch::Tensor sole_height(const motion::FkResult& fk, const BipedJoints& b, const motion::Skeleton& s) {
  std::vector<torch::Tensor> heights;
  const auto opts = fk.positions.options();
  for (size_t i = 0; i < 2; ++i) {
    const int64_t foot = b.foot[i];
    const int64_t toe = b.toe[i];
    const motion::Vec3 ball = s.offsets[static_cast<size_t>(toe)];
    const motion::Vec3 tip = s.end_sites[static_cast<size_t>(toe)].at(0);
    // The heel sits straight below the ankle, 3 cm behind it.
    torch::Tensor heel_offset = torch::tensor({0.0, ball[1], -3.0}, opts);
    torch::Tensor tip_offset = torch::tensor({tip[0], tip[1], tip[2]}, opts);
    auto global = [&](int64_t joint, const torch::Tensor& offset) {
      return fk.positions.select(1, joint) + torch::matmul(fk.rotations.select(1, joint), offset);
    };
    heights.push_back(global(foot, heel_offset).select(-1, 1));
    heights.push_back(fk.positions.select(1, toe).select(-1, 1));
    heights.push_back(global(toe, tip_offset).select(-1, 1));
  }
  return std::get<0>(torch::stack(heights, 1).min(1));
}

}  // namespace

Clip synthesize_gait(const GaitStyle& style, double seconds, double fps, uint64_t seed, double heading_rad) {
  validate_gait_style(style);
  if (!std::isfinite(seconds) || seconds <= 0.0) throw Error("synthesize_gait: seconds must be > 0 and finite");
  if (!std::isfinite(fps) || fps <= 0.0) throw Error("synthesize_gait: fps must be > 0 and finite");
  if (!std::isfinite(heading_rad)) throw Error("synthesize_gait: heading_rad is not finite");
  const double frames_real = std::round(seconds * fps);
  if (frames_real < 2.0 || frames_real > 1e7) {
    throw Error("synthesize_gait: seconds * fps = " + std::to_string(seconds * fps) +
                " frames; need between 2 and 1e7");
  }
  const auto frames = static_cast<int64_t>(frames_real);

  Clip clip;
  clip.skeleton = synthetic_biped();
  clip.fps = fps;
  const BipedJoints b(clip.skeleton);
  const int64_t joints = clip.skeleton.num_joints();

  Random random(seed);
  const double phase0 = random.uniform(0.0, 2.0 * M_PI);
  const double start_x = random.uniform(-100.0, 100.0);
  const double start_z = random.uniform(-100.0, 100.0);
  // An actor's idiosyncrasy: constant offsets up to 2 degrees on every
  // non-root joint (constant, so no frequency content is added).
  std::vector<Euler> quirk(static_cast<size_t>(joints));
  const double quirk_max = 2.0 * M_PI / 180.0;
  for (int64_t j = 1; j < joints; ++j) {
    quirk[j] = {random.uniform(-quirk_max, quirk_max), random.uniform(-quirk_max, quirk_max),
                random.uniform(-quirk_max, quirk_max)};
  }

  const double omega = 2.0 * M_PI * style.stride_hz;
  const double forward_x = std::sin(heading_rad), forward_z = std::cos(heading_rad);
  const double left_x = std::cos(heading_rad), left_z = -std::sin(heading_rad);
  torch::Tensor angles = torch::empty({frames, joints, 3}, torch::kFloat64);
  torch::Tensor root = torch::empty({frames, 3}, torch::kFloat64);
  auto angle_acc = angles.accessor<double, 3>();
  auto root_acc = root.accessor<double, 2>();
  std::vector<Euler> pose(static_cast<size_t>(joints));
  for (int64_t t = 0; t < frames; ++t) {
    const double time = static_cast<double>(t) / fps;
    const double phase = omega * time + phase0;
    pose_at_phase(style, b, phase, pose);
    for (int64_t j = 0; j < joints; ++j) {
      angle_acc[t][j][0] = pose[j].z + quirk[j].z;
      angle_acc[t][j][1] = pose[j].x + quirk[j].x;
      angle_acc[t][j][2] = pose[j].y + quirk[j].y;
    }
    // Sway toward the stance leg: the left foot is in mid-stance at phase = pi.
    const double along = style.speed_cm_s * time;
    const double sideways = -style.hip_sway_cm * std::cos(phase);
    root_acc[t][0] = start_x + along * forward_x + sideways * left_x;
    root_acc[t][1] = style.bounce_cm * std::cos(2.0 * phase + style.bounce_phase_rad);
    root_acc[t][2] = start_z + along * forward_z + sideways * left_z;
  }

  torch::Tensor local = motion::euler_to_matrix(angles, "ZXY");
  // The heading turns the whole body: it is composed in front of the pelvis.
  torch::Tensor heading = motion::rotation_about_y(torch::tensor(heading_rad, torch::kFloat64));
  local.select(1, 0).copy_(torch::matmul(heading, local.select(1, 0)));

  // Lift the root so the lowest sole point of the clip lies on y = 0.
  const motion::FkResult fk =
      motion::forward_kinematics(local, root, clip.skeleton.offset_tensor(torch::kFloat64), clip.skeleton.parents);
  const double lowest = sole_height(fk, b, clip.skeleton).min().item<double>();
  root.select(1, 1).sub_(lowest);

  clip.rotations = motion::quat_normalize(motion::matrix_to_quat(local)).to(torch::kFloat32).contiguous();
  clip.root_positions = root.to(torch::kFloat32).contiguous();
  clip.name = "synthetic_" + style.name;
  clip.labels["style"] = style.name;
  clip.labels["stride_hz"] = decimal(style.stride_hz);
  clip.labels["speed_cm_s"] = decimal(style.speed_cm_s);
  clip.labels["heading_rad"] = decimal(heading_rad);
  return clip;
}

GaitStyle jittered_style(const GaitStyle& style, const SyntheticOptions& options, uint64_t seed) {
  Random random(seed);
  const double fj = options.frequency_jitter;
  const double aj = options.amplitude_jitter;
  GaitStyle out = style;
  out.stride_hz *= 1.0 + random.uniform(-fj, fj);
  for (double* value : {&out.speed_cm_s, &out.arm_swing_rad, &out.bounce_cm, &out.lean_rad, &out.knee_lift_rad,
                        &out.hip_swing_rad, &out.knee_bend_rad, &out.elbow_bend_rad, &out.hip_sway_cm,
                        &out.pelvis_twist_rad, &out.pelvis_tilt_rad}) {
    *value *= 1.0 + random.uniform(-aj, aj);
  }
  // Scaling may not carry the hip past its limit.
  out.hip_swing_rad = std::min(out.hip_swing_rad, 1.5);
  return out;
}

std::vector<Clip> synthetic_dataset(const SyntheticOptions& options) {
  if (options.clips_per_style < 1) throw Error("synthetic_dataset: clips_per_style must be >= 1");
  if (options.styles.empty()) throw Error("synthetic_dataset: no styles");
  for (const auto& [value, field] : {std::pair<double, const char*>{options.frequency_jitter, "frequency_jitter"},
                                     {options.amplitude_jitter, "amplitude_jitter"}}) {
    if (!std::isfinite(value) || value < 0.0 || value >= 0.5) {
      throw Error(std::string("synthetic_dataset: ") + field + " must be in [0, 0.5)");
    }
  }
  std::vector<Clip> clips;
  clips.reserve(options.styles.size() * static_cast<size_t>(options.clips_per_style));
  for (size_t s = 0; s < options.styles.size(); ++s) {
    validate_gait_style(options.styles[s]);
    for (int64_t k = 0; k < options.clips_per_style; ++k) {
      // One independent stream per clip, so adding styles or clips leaves
      // the earlier clips unchanged.
      Random random(mix_seed(mix_seed(options.seed, s), static_cast<uint64_t>(k)));
      const GaitStyle style = jittered_style(options.styles[s], options, random.next());
      const double heading = options.random_heading ? random.uniform(-M_PI, M_PI) : 0.0;
      Clip clip = synthesize_gait(style, options.seconds, options.fps, random.next(), heading);
      clip.name = "synthetic_" + style.name + "_" + std::to_string(k);
      clips.push_back(std::move(clip));
    }
  }
  return clips;
}

}  // namespace funphase::data
