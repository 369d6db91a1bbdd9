// Procedurally generated biped gaits whose true frequencies are known: the
// default data of `make demo` and a fixture with known answers for every
// module (the phase autoencoder must recover `stride_hz` from these clips).
//
// Usage:
//   auto clips = funphase::data::synthetic_dataset();          // 5 styles x 4 clips, 8 s at 60 fps
//   double truth = std::stod(clips[0].labels.at("stride_hz"));  // cycles per second
//
// The motion is a kinematic gait cycle, not a simulation. Each foot is
// planted on the ground (y = 0) for duty_factor of a cycle and fixed in the
// world there, rolling from heel to ball; in the swing it travels forward
// and lifts. The root moves at speed_cm_s along the heading, bounces at
// 2 * stride_hz and sways toward the stance leg at stride_hz; the legs reach
// the feet by two-bone inverse kinematics, so the hip flexion (the thigh
// swinging forward and back) oscillates at stride_hz, the right leg half a
// cycle behind the left, and the feet do not skate. The root height is
// chosen from the leg length: as high as lets both legs reach their feet in
// every frame, lowered by the crouch that knee_bend_rad asks for. Arms swing
// opposite to the legs, the pelvis twists and tilts, the trunk leans
// forward. Stride length is speed_cm_s / stride_hz.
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

// SplitMix64 (Steele et al. 2014): a tiny generator whose stream is the same
// on every platform and standard library (std::uniform_real_distribution is
// not specified bit for bit), so synthetic data is reproducible everywhere.
class SplitMix64 {
 public:
  explicit SplitMix64(uint64_t seed) : state_(seed) {}
  uint64_t next() {
    uint64_t z = (state_ += 0x9E3779B97F4A7C15ULL);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
    return z ^ (z >> 31);
  }
  double uniform() { return static_cast<double>(next() >> 11) * 0x1.0p-53; }  // [0, 1)
  double uniform(double low, double high) { return low + (high - low) * uniform(); }  // [low, high)

 private:
  uint64_t state_;
};

// One gait style. Amplitudes are peak values (a sinusoid's amplitude), all >= 0.
struct GaitStyle {
  std::string name;             // label, e.g. "walk"; non-empty, letters, digits, '_' and '-' only
  double stride_hz = 0.0;       // full gait cycles per second (left + right step), > 0: the true frequency
  double speed_cm_s = 0.0;      // forward root speed along the heading, >= 0
  double arm_swing_rad = 0.0;   // shoulder flexion amplitude (arm opposite to the leg of its side)
  double bounce_cm = 0.0;       // vertical root oscillation amplitude, at 2 * stride_hz (two steps a cycle)
  double lean_rad = 0.0;        // constant forward trunk lean (posture), may be negative
  // Swing foot clearance, given as the knee flexion that would lift the
  // ankle this high under a vertical thigh: lift = shin * (1 - cos(knee_lift_rad)).
  // The knee flexion itself follows from the leg's inverse kinematics. In [0, pi).
  double knee_lift_rad = 0.0;
  double knee_bend_rad = 0.0;   // knee flexion at mid-stance: how crouched the gait is, in [0, pi/2]
  double elbow_bend_rad = 0.0;  // constant elbow flexion
  double hip_sway_cm = 0.0;     // lateral root sway amplitude toward the stance leg, at stride_hz
  double pelvis_twist_rad = 0.0;  // pelvis yaw amplitude (hip of the forward leg leads), at stride_hz
  double pelvis_tilt_rad = 0.0;   // pelvis roll amplitude (swing-side hip drops), at stride_hz
  // Phase of the bounce relative to the legs: 0 puts the root highest at
  // mid-stance (walking, the vaulting leg); pi puts it lowest there (running,
  // the leg as a spring with a flight phase).
  double bounce_phase_rad = 0.0;
  double duty_factor = 0.6;       // share of a cycle each foot is on the ground, in (0.2, 0.9)
  double heel_strike_rad = 0.0;   // foot dorsiflexion (toe up) as the heel touches down, >= 0
  double toe_off_rad = 0.0;       // foot plantarflexion (heel up) as the toe leaves, >= 0
};

// The built-in styles: walk, march, jog, sneak, shuffle (an elderly gait).
// Every pair's stride_hz ratio exceeds 1.05 / 0.95, so their ranges never
// overlap under the default 5 % frequency jitter. See docs/synthetic.md.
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
// small constant posture offsets of the upper-body joints (an actor's
// idiosyncrasy, <= 2 degrees); same arguments give identical clips.
// heading_rad turns the walking direction about +Y (0 walks along +Z, pi/2
// along +X). Returns T = round(seconds * fps) frames (2 to 1e7). Labels: "style",
// "stride_hz", "speed_cm_s", "heading_rad" (decimal strings, full
// precision). Throws funphase::Error for a bad style, seconds or fps <= 0
// or not finite, or a frame count out of range.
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
