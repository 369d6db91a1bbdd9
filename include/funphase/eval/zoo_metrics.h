// The multi-skeleton generation metrics of the paper's Table 3, after AnyTop's
// protocol on Truebones Zoo (Gat et al. 2025, from SinMDM / GANimator):
// coverage of the real motion by the generated, local, inter and intra
// diversity. docs/generation-metrics.md gives the procedure and what each
// choice below reads AnyTop's description as.
//
// Everything is per character (one skeleton): generated motions are compared
// with that character's real motions only; zoo_summary() averages over
// characters, as Table 3 does.
//
// Units: positions are divided by the character's mean bone length (AnyTop
// scales every character to a common mean bone length), so a cost of 1 is one
// mean bone. The coverage threshold is in the same unit.
//
// Windows: every `window`-frame stretch of a motion (stride `stride`), moved
// into its canonical frame (data/canonical.h: the first frame's root on the
// ground origin, facing +Z; heights kept). The cost of two windows is the mean
// over frames and joints of the Euclidean distance between their joints.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <nlohmann/json_fwd.hpp>
#include <torch/types.h>

#include "funphase/data/canonical.h"
#include "funphase/data/clip.h"
#include "funphase/eval/generation_metrics.h"

namespace funphase::eval {

struct ZooMetricOptions {
  int64_t window = 15;       // tmin frames per compared stretch (AnyTop: 15), >= 2
  int64_t stride = 1;        // frames between window starts, >= 1
  // Frames between the real motion's window starts in zoo_scores (0: stride),
  // to thin a character with far more real motion than generated.
  int64_t real_stride = 0;
  double threshold = 0.349;  // coverage: a real window is covered below this cost (mean bones)
};
// Throws funphase::Error naming the bad field.
void validate_zoo_options(const ZooMetricOptions& options);

// Mean length of the skeleton's bones in cm: the mean |offset| over joints
// with a parent. Throws funphase::Error when the skeleton has no bone of
// positive length.
double mean_bone_length(const motion::Skeleton& skeleton);

// One motion as the metrics read it.
struct ZooMotion {
  torch::Tensor positions;  // [T, J, 3] float64 global joint positions in mean bone lengths
  torch::Tensor facing;     // [T, 3] unit facing directions on the ground (data::facing_directions)
};
// A clip's: forward kinematics divided by its mean bone length, facing by
// training's rule (the hip or shoulder pair, else the root rotation's +Z).
ZooMotion zoo_motion(const data::Clip& clip);
// From positions already in the unit wanted: facing from the joint pair, +Z
// where there is none.
ZooMotion zoo_motion(const torch::Tensor& positions, const data::FacingJoints& facing);

// Canonical windows [N, window, J, 3] of one motion (float64; N = 0 when it
// is shorter than a window), each turned by its first frame's facing.
torch::Tensor canonical_windows(const ZooMotion& motion, const ZooMetricOptions& options);

// Cost of every pair: a [A, W, J, 3], b [B, W, J, 3] -> [A, B], the mean over
// W·J joints of ‖a − b‖.
torch::Tensor window_costs(const torch::Tensor& a, const torch::Tensor& b);
// For every window of `a`, the cost of its best match in `b`: [A] (b not
// empty). Computed in blocks, so neither set needs to fit as pairs in memory.
torch::Tensor nearest_costs(const torch::Tensor& a, const torch::Tensor& b);

// Mean cost between distinct windows of one motion (windows [N, W, J, 3],
// N >= 2), over the N(N−1)/2 pairs: how much a motion varies within itself.
double intra_diversity(const torch::Tensor& windows);

// One character's scores.
struct ZooScores {
  std::string character;
  double coverage = 0.0;           // share of real windows whose best generated match costs < threshold, [0, 1]
  // The median over real windows of that best-match cost (the lower middle
  // value): about the threshold at which coverage is one half (mean bones).
  double median_match = 0.0;
  double local_diversity = 0.0;    // mean over generated windows of the best-match cost against real windows
  double inter_diversity = 0.0;    // mean over pairs of generated motions of their per-frame joint distance
  double intra_generated = 0.0;    // mean intra_diversity over generated motions
  double intra_real = 0.0;         // the same over real motions
  double intra_diversity_diff = 0.0;  // |intra_generated − intra_real|
  int64_t generated_motions = 0, real_motions = 0;
  int64_t generated_windows = 0, real_windows = 0;
};

// generated and real: one character's motions (zoo_motion), all of one
// skeleton. Inter diversity reads every generated motion whole in its
// canonical frame, over the frames all of them have. Intra diversity is NaN
// for a side where no motion holds two windows. Throws funphase::Error when
// either side has no window, fewer than two generated motions, or joint
// counts differ.
ZooScores zoo_scores(const std::vector<ZooMotion>& generated, const std::vector<ZooMotion>& real,
                     const ZooMetricOptions& options);

// Table 3's row: each score's mean ± sample std over characters (intra
// diversity diff over those where it is defined).
struct ZooSummary {
  MeanStd coverage, local_diversity, inter_diversity, intra_diversity_diff;
  std::vector<ZooScores> characters;
};
ZooSummary zoo_summary(std::vector<ZooScores> characters);

// results.md: Table 3 (the summary row, then one row per character), and
// results.json (every value, NaN as null).
std::string zoo_markdown(const ZooSummary& summary, const std::string& label, const ZooMetricOptions& options);
nlohmann::json zoo_json(const ZooSummary& summary, const ZooMetricOptions& options);

}  // namespace funphase::eval
