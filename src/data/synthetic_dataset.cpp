// The synthetic dataset: jittered styles, one independent random stream per clip.
#include <algorithm>
#include <cmath>
#include <string>
#include <utility>
#include <vector>

#include "funphase/core/error.h"
#include "funphase/data/synthetic.h"

namespace funphase::data {
namespace {

// Seed of stream b within stream a.
uint64_t mix_seed(uint64_t a, uint64_t b) { return SplitMix64(a * 0x100000001B3ULL ^ (b + 0x632BE59BD9B4E019ULL)).next(); }

}  // namespace

GaitStyle jittered_style(const GaitStyle& style, const SyntheticOptions& options, uint64_t seed) {
  SplitMix64 random(seed);
  const double fj = options.frequency_jitter;
  const double aj = options.amplitude_jitter;
  GaitStyle out = style;
  out.stride_hz *= 1.0 + random.uniform(-fj, fj);
  for (double* value : {&out.speed_cm_s, &out.arm_swing_rad, &out.bounce_cm, &out.lean_rad, &out.knee_lift_rad,
                        &out.knee_bend_rad, &out.heel_strike_rad, &out.toe_off_rad, &out.elbow_bend_rad, &out.hip_sway_cm,
                        &out.pelvis_twist_rad, &out.pelvis_tilt_rad}) {
    *value *= 1.0 + random.uniform(-aj, aj);
  }
  // Scaling may not carry a value past its limit.
  out.knee_bend_rad = std::min(out.knee_bend_rad, M_PI / 2);
  out.knee_lift_rad = std::min(out.knee_lift_rad, 3.0);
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
      SplitMix64 random(mix_seed(mix_seed(options.seed, s), static_cast<uint64_t>(k)));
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
