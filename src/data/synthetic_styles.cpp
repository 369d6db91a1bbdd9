// The synthetic biped and its built-in gait styles (synthetic.h).
#include <cctype>
#include <cmath>
#include <string>
#include <vector>

#include "funphase/core/error.h"
#include "funphase/data/synthetic.h"

namespace funphase::data {
namespace {

// Leg segment lengths, cm: hip joint below Hips, thigh, shin, ankle height.
constexpr double kHipDrop = 6.0;
constexpr double kThigh = 43.0;
constexpr double kShin = 41.0;
constexpr double kAnkleHeight = 7.0;

}  // namespace

double synthetic_hip_height_cm() { return kHipDrop + kThigh + kShin + kAnkleHeight; }

motion::Skeleton synthetic_biped() {
  motion::Skeleton s;
  auto add = [&s](const std::string& name, int64_t parent, motion::Vec3 offset,
                  std::vector<motion::Vec3> end_sites = {}) {
    s.names.push_back(name);
    s.parents.push_back(parent);
    s.offsets.push_back(offset);
    s.euler_orders.push_back("ZXY");
    s.end_sites.push_back(std::move(end_sites));
    return static_cast<int64_t>(s.names.size()) - 1;
  };
  const int64_t hips = add("Hips", -1, {0.0, synthetic_hip_height_cm(), 0.0});
  const int64_t spine = add("Spine", hips, {0.0, 10.0, 0.0});
  const int64_t chest = add("Chest", spine, {0.0, 14.0, 0.0});
  const int64_t neck = add("Neck", chest, {0.0, 22.0, 0.0});
  add("Head", neck, {0.0, 9.0, 2.0}, {{0.0, 17.0, 0.0}});
  // Arms hang down in the rest pose, so shoulder flexion is a rotation about X.
  for (const auto& [side, sign] : {std::pair<const char*, double>{"Left", 1.0}, {"Right", -1.0}}) {
    const std::string prefix = side;
    const int64_t shoulder = add(prefix + "Shoulder", chest, {sign * 4.0, 19.0, 0.0});
    const int64_t arm = add(prefix + "Arm", shoulder, {sign * 13.0, 0.0, 0.0});
    const int64_t forearm = add(prefix + "ForeArm", arm, {0.0, -28.0, 0.0});
    add(prefix + "Hand", forearm, {0.0, -25.0, 0.0}, {{0.0, -17.0, 0.0}});
  }
  // The toe joint (ball of the foot) and its end site (tip) rest on y = 0.
  for (const auto& [side, sign] : {std::pair<const char*, double>{"Left", 1.0}, {"Right", -1.0}}) {
    const std::string prefix = side;
    const int64_t up_leg = add(prefix + "UpLeg", hips, {sign * 9.0, -kHipDrop, 0.0});
    const int64_t leg = add(prefix + "Leg", up_leg, {0.0, -kThigh, 0.0});
    const int64_t foot = add(prefix + "Foot", leg, {0.0, -kShin, 0.0});
    add(prefix + "Toe", foot, {0.0, -kAnkleHeight, 13.0}, {{0.0, 0.0, 7.0}});
  }
  s.validate();
  return s;
}

namespace {

GaitStyle walk_style() {
  GaitStyle walk;
  walk.name = "walk";
  walk.stride_hz = 0.90;
  walk.speed_cm_s = 130.0;
  walk.arm_swing_rad = 0.35;
  walk.bounce_cm = 2.5;
  walk.lean_rad = 0.05;
  walk.knee_lift_rad = 0.7;
  walk.knee_bend_rad = 0.15;
  walk.elbow_bend_rad = 0.25;
  walk.hip_sway_cm = 2.5;
  walk.pelvis_twist_rad = 0.10;
  walk.pelvis_tilt_rad = 0.06;
  walk.duty_factor = 0.6;
  walk.heel_strike_rad = 0.25;
  walk.toe_off_rad = 0.9;
  return walk;
}

GaitStyle march_style() {
  GaitStyle march = walk_style();  // the fields not set here are the walk's
  march.name = "march";
  march.stride_hz = 1.05;
  march.speed_cm_s = 120.0;
  march.arm_swing_rad = 0.75;
  march.bounce_cm = 3.0;
  march.lean_rad = -0.02;
  march.knee_lift_rad = 1.5;
  march.knee_bend_rad = 0.05;
  march.elbow_bend_rad = 0.10;
  march.hip_sway_cm = 1.5;
  march.pelvis_twist_rad = 0.05;
  march.pelvis_tilt_rad = 0.04;
  march.duty_factor = 0.58;
  march.heel_strike_rad = 0.1;
  march.toe_off_rad = 0.6;
  return march;
}

GaitStyle jog_style() {
  GaitStyle jog = walk_style();  // the fields not set here are the walk's
  jog.name = "jog";
  jog.stride_hz = 1.40;
  jog.speed_cm_s = 270.0;
  jog.arm_swing_rad = 0.45;
  jog.bounce_cm = 4.5;
  jog.lean_rad = 0.15;
  jog.knee_lift_rad = 1.3;
  jog.knee_bend_rad = 0.45;
  jog.elbow_bend_rad = 1.4;
  jog.hip_sway_cm = 1.5;
  jog.pelvis_twist_rad = 0.12;
  jog.pelvis_tilt_rad = 0.05;
  jog.bounce_phase_rad = M_PI;  // lowest at mid-stance, highest in flight
  jog.duty_factor = 0.38;
  jog.heel_strike_rad = 0.05;
  jog.toe_off_rad = 0.8;
  return jog;
}

GaitStyle sneak_style() {
  GaitStyle sneak = walk_style();  // the fields not set here are the walk's
  sneak.name = "sneak";
  sneak.stride_hz = 0.60;
  sneak.speed_cm_s = 55.0;
  sneak.arm_swing_rad = 0.12;
  sneak.bounce_cm = 1.0;
  sneak.lean_rad = 0.35;
  sneak.knee_lift_rad = 0.8;
  sneak.knee_bend_rad = 0.6;
  sneak.elbow_bend_rad = 0.9;
  sneak.hip_sway_cm = 3.0;
  sneak.pelvis_twist_rad = 0.06;
  sneak.pelvis_tilt_rad = 0.04;
  sneak.duty_factor = 0.72;
  sneak.heel_strike_rad = 0.05;
  sneak.toe_off_rad = 0.5;
  return sneak;
}

GaitStyle shuffle_style() {
  GaitStyle shuffle = walk_style();  // the fields not set here are the walk's
  shuffle.name = "shuffle";
  shuffle.stride_hz = 0.75;
  shuffle.speed_cm_s = 65.0;
  shuffle.arm_swing_rad = 0.10;
  shuffle.bounce_cm = 1.2;
  shuffle.lean_rad = 0.30;
  shuffle.knee_lift_rad = 0.45;
  shuffle.knee_bend_rad = 0.25;
  shuffle.elbow_bend_rad = 0.5;
  shuffle.hip_sway_cm = 3.5;
  shuffle.pelvis_twist_rad = 0.04;
  shuffle.pelvis_tilt_rad = 0.03;
  shuffle.duty_factor = 0.72;
  shuffle.heel_strike_rad = 0.05;
  shuffle.toe_off_rad = 0.3;
  return shuffle;
}

}  // namespace

const std::vector<GaitStyle>& default_gait_styles() {
  // Cadence, speed and duty factor follow human gait data roughly: walking
  // about 108 steps a minute at 1.3 m/s with 60 % stance, jogging with a
  // flight phase (stance under half the cycle). Frequencies are spaced so
  // that no two styles' jittered ranges overlap at the default 5 % jitter
  // (each neighbour ratio exceeds 1.05 / 0.95).
  static const std::vector<GaitStyle> styles = {walk_style(), march_style(), jog_style(), sneak_style(), shuffle_style()};
  return styles;
}

void validate_gait_style(const GaitStyle& style) {
  const std::string where = "gait style '" + style.name + "': ";
  if (style.name.empty()) throw Error("gait style: empty name");
  for (unsigned char c : style.name) {
    if (!std::isalnum(c) && c != '_' && c != '-') {
      throw Error(where + "name may hold only letters, digits, '_' and '-' (it becomes a clip name)");
    }
  }
  auto finite = [&](double value, const char* field) {
    if (!std::isfinite(value)) throw Error(where + field + " is not finite");
  };
  auto non_negative = [&](double value, const char* field) {
    finite(value, field);
    if (value < 0.0) throw Error(where + field + " = " + std::to_string(value) + " is negative");
  };
  finite(style.stride_hz, "stride_hz");
  if (style.stride_hz <= 0.0) throw Error(where + "stride_hz = " + std::to_string(style.stride_hz) + " must be > 0");
  non_negative(style.speed_cm_s, "speed_cm_s");
  non_negative(style.arm_swing_rad, "arm_swing_rad");
  non_negative(style.bounce_cm, "bounce_cm");
  finite(style.lean_rad, "lean_rad");
  non_negative(style.knee_lift_rad, "knee_lift_rad");
  if (style.knee_lift_rad >= M_PI) throw Error(where + "knee_lift_rad must be < pi");
  non_negative(style.knee_bend_rad, "knee_bend_rad");
  if (style.knee_bend_rad > M_PI / 2) throw Error(where + "knee_bend_rad must be <= pi/2");
  non_negative(style.elbow_bend_rad, "elbow_bend_rad");
  non_negative(style.hip_sway_cm, "hip_sway_cm");
  non_negative(style.pelvis_twist_rad, "pelvis_twist_rad");
  non_negative(style.pelvis_tilt_rad, "pelvis_tilt_rad");
  finite(style.bounce_phase_rad, "bounce_phase_rad");
  finite(style.duty_factor, "duty_factor");
  if (style.duty_factor <= 0.2 || style.duty_factor >= 0.9) {
    throw Error(where + "duty_factor = " + std::to_string(style.duty_factor) + " must be in (0.2, 0.9)");
  }
  non_negative(style.heel_strike_rad, "heel_strike_rad");
  non_negative(style.toe_off_rad, "toe_off_rad");
  if (style.heel_strike_rad >= 1.0 || style.toe_off_rad >= 1.2) {
    throw Error(where + "heel_strike_rad must be < 1 and toe_off_rad < 1.2");
  }
}

}  // namespace funphase::data
