// Procedurally generated biped gaits whose true frequencies are known: the
// default data of `make demo` and a fixture with known answers for every
// module (the phase autoencoder must recover `stride_hz` from these clips).
//
// Usage:
//   auto clips = funphase::data::synthetic_dataset();          // 5 styles x 4 clips, 8 s at 60 fps
//   double truth = std::stod(clips[0].labels.at("stride_hz"));  // cycles per second
//
// The motion is a kinematic walk cycle, not a simulation. With the gait
// phase phi = 2*pi*stride_hz*t + phase0 (left leg; the right leg runs half a
// cycle behind):
//   left hip flexion  = hip_swing_rad * sin(phi)            (dominant frequency stride_hz)
//   root height       = base + bounce_cm * cos(2*phi + bounce_phase_rad)  (2*stride_hz)
//   root ground track = start + speed_cm_s * t along the heading, plus a lateral sway
// knees flex during swing, ankles keep the foot about flat, arms swing
// opposite to the legs, the pelvis twists and tilts, the trunk leans
// forward. `base` is chosen with forward kinematics so the lowest foot
// point of the clip touches the ground plane y = 0.
//
// Skeleton axes follow architecture.md: Y up, the character faces +Z at
// heading 0 and its left side is +X. Lengths in cm, angles in radians, times
// in seconds.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "funphase/data/clip.h"
#include "funphase/motion/skeleton.h"

namespace funphase::data {

// One gait style. Amplitudes are peak values (a sinusoid's amplitude), all >= 0.
struct GaitStyle {
  std::string name;             // label, e.g. "walk"; non-empty
  double stride_hz = 0.0;       // full gait cycles per second (left + right step), > 0: the true frequency
  double speed_cm_s = 0.0;      // forward root speed along the heading, >= 0
  double arm_swing_rad = 0.0;   // shoulder flexion amplitude (arm opposite to the leg of its side)
  double bounce_cm = 0.0;       // vertical root oscillation amplitude, at 2 * stride_hz (two steps a cycle)
  double lean_rad = 0.0;        // constant forward trunk lean (posture), may be negative
  double knee_lift_rad = 0.0;   // extra knee flexion at the peak of the swing
  double hip_swing_rad = 0.0;   // hip flexion amplitude (thigh forward/back), < pi/2
  double knee_bend_rad = 0.0;   // constant knee flexion of the whole cycle (crouched gaits)
  double elbow_bend_rad = 0.0;  // constant elbow flexion
  double hip_sway_cm = 0.0;     // lateral root sway amplitude toward the stance leg, at stride_hz
  double pelvis_twist_rad = 0.0;  // pelvis yaw amplitude (hip of the forward leg leads), at stride_hz
  double pelvis_tilt_rad = 0.0;   // pelvis roll amplitude (swing-side hip drops), at stride_hz
  // Phase of the bounce relative to the legs: 0 puts the root highest at
  // mid-stance (walking, the vaulting leg); pi puts it lowest there (running,
  // the leg as a spring with a flight phase).
  double bounce_phase_rad = 0.0;
};

// The built-in styles: walk, march, jog, sneak, shuffle (an elderly gait).
// Every pair differs in stride_hz by more than twice the default jitter.
const std::vector<GaitStyle>& default_gait_styles();

// Throws funphase::Error naming the style and the field when a value is out
// of range or not finite.
void validate_gait_style(const GaitStyle& style);

// The 21-joint biped every synthetic clip uses (Hips is the root; spine,
// neck and head; shoulder, arm, forearm, hand per side; up-leg, leg, foot,
// toe per side). Offsets in cm, rest pose standing with arms hanging down,
// euler orders "ZXY", an End Site under Head, both hands and both toes.
// The toe joints rest at y = 0 when Hips is at synthetic_hip_height_cm().
motion::Skeleton synthetic_biped();
// Height of Hips above the ground in the rest pose, cm.
double synthetic_hip_height_cm();

// Synthesizes one clip of `style` exactly as given (no jitter). The seed
// picks the start phase of the cycle, the start position on the ground and
// small constant per-joint posture offsets (an actor's idiosyncrasy, <= 2
// degrees); same arguments give identical clips. heading_rad turns the
// walking direction about +Y (0 walks along +Z, pi/2 along +X).
// Returns T = round(seconds * fps) frames (at least 2). Labels: "style",
// "stride_hz", "speed_cm_s", "heading_rad" (decimal strings, full
// precision). Throws funphase::Error for a bad style, seconds or fps <= 0
// or not finite, or fewer than 2 frames.
Clip synthesize_gait(const GaitStyle& style, double seconds, double fps, uint64_t seed, double heading_rad = 0.0);

struct SyntheticOptions {
  int64_t clips_per_style = 4;   // >= 1
  double seconds = 8.0;          // clip length, > 0
  double fps = 60.0;             // > 0
  uint64_t seed = 0;             // the whole dataset is a function of this
  // Per-clip relative jitter, uniform in [-j, j]: stride_hz is scaled by
  // (1 + u) and, independently, every amplitude and the speed by their own
  // (1 + u'). Both in [0, 0.5).
  double frequency_jitter = 0.05;
  double amplitude_jitter = 0.10;
  // The heading of every clip is drawn uniformly in [-pi, pi) when true;
  // 0 (walking along +Z) when false.
  bool random_heading = true;
  std::vector<GaitStyle> styles = default_gait_styles();  // non-empty
};

// Applies the jitter of `options` to `style` with the given seed (the
// frequency, the amplitudes and the speed; the name is kept). Pure.
GaitStyle jittered_style(const GaitStyle& style, const SyntheticOptions& options, uint64_t seed);

// clips_per_style clips for each style, style-major order, named
// "synthetic_<style>_<k>" (k from 0). Each clip's exact (jittered) stride
// frequency is in labels["stride_hz"]. Throws funphase::Error for bad options.
std::vector<Clip> synthetic_dataset(const SyntheticOptions& options = {});

}  // namespace funphase::data
