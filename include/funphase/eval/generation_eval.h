// The generation comparison of the paper (Table 2; Table 6, the phase
// transform ablation) for any set of trained diffusion runs, judged by one
// style classifier against real motion of one dataset. What `funphase
// eval-gen` runs; docs/generation-metrics.md gives the procedure and every
// formula.
//
// Procedure, per diffusion run and DDIM step count:
//   for each repeat r < repeats, for each style the run and the classifier
//   share: generate `count` motions of that style (DDIM, seed from (seed, r,
//   style)), each one classifier window long (60 frames at 30 fps), at the
//   classifier's frame rate; time the sampling.
//   FID: classifier features of all motions of repeat r against the features
//   of every window of the classifier's training clips (the reference set);
//   mean ± std over repeats. Diversity likewise (per style, then averaged).
//   Accuracy: share of motions the classifier labels with the requested style.
//   Foot sliding, coherence, ACCL: eval/metrics.h over every generated motion.
// "Real motion": the same numbers for windows of the classifier's held-out
// clips (drawn per repeat, `count` per style, so FID sees equal set sizes),
// physical metrics over those clips whole.
#pragma once

#include <cstdint>
#include <functional>
#include <map>
#include <string>
#include <vector>

#include <nlohmann/json_fwd.hpp>

#include "funphase/data/clip.h"
#include "funphase/diffusion/generate.h"
#include "funphase/eval/generation_metrics.h"
#include "funphase/eval/style_training.h"

namespace funphase::eval {

struct GenerationEvalOptions {
  int64_t count = 32;                 // motions per style and repeat (>= 2: diversity needs pairs)
  int64_t repeats = 3;                // FID and diversity are mean ± std over repeats (>= 1)
  std::vector<int64_t> steps{100};    // DDIM step counts; every run is evaluated at each
  double eta = 0.0;                   // DDIM η
  double guidance = 1.0;              // classifier-free guidance scale (1: off)
  uint64_t seed = 0;
  std::vector<std::string> foot_patterns;  // empty: the default patterns (toes)
};
// Throws funphase::Error naming the first bad field.
void validate_generation_eval_options(const GenerationEvalOptions& options);

// One row of Table 2 (a run at one step count, or real motion).
struct GenerationRow {
  std::string label;        // "FunPhase", "Function Diff.", "Real motion"
  std::string variant;      // DiffusionRun::variant() ("" for real motion)
  std::string run;          // run folder ("" for real motion)
  bool phase_transform = false;
  int64_t steps = 0;        // DDIM steps (0 for real motion)
  MeanStd fid;              // over repeats
  MeanStd fid_per_feature;  // CAMDM's FID / feature size, over repeats
  double accuracy = 0.0;    // in [0, 1]
  MeanStd diversity;        // cm, over repeats
  double foot_sliding = 0.0;
  double coherence = 0.0;
  double accl = 0.0;        // m/s² (eval/metrics.h "acl")
  double seconds_per_motion = 0.0;  // sampling wall time / motions (0 for real motion)
  int64_t motions = 0;      // motions (or real windows) per repeat
};

struct GenerationResults {
  std::vector<GenerationRow> rows;   // runs × steps, in the order given
  GenerationRow real;
  std::vector<std::string> styles;   // the styles evaluated
  // Styles without a held-out window (the classifier's split is by clip, not
  // stratified): the real-motion row covers the others.
  std::vector<std::string> real_missing_styles;
  int64_t reference_windows = 0;     // FID reference set size
  int64_t main_steps = 0;            // the step count Table 2 shows (the largest given)
  // Pairs (row without, row with) of runs differing only in the phase
  // transform, at main_steps: Table 6.
  std::vector<std::pair<int64_t, int64_t>> phase_ablation;
  std::string classifier_dir;
  double classifier_heldout_accuracy = 0.0;
};

using GenerationProgress = std::function<void(const std::string& what, int64_t done, int64_t total)>;

// Runs the procedure above. `clips` is the classifier's data (same folder,
// same order as it was trained on, so the held-out split is reproduced).
// Throws funphase::Error when a run shares no style with the classifier, a
// run's skeleton is not the classifier's, or there is no held-out window at
// all.
GenerationResults evaluate_generation(const TrainedStyleClassifier& classifier, const std::vector<data::Clip>& clips,
                                      std::vector<diffusion::DiffusionRun*> runs,
                                      const GenerationEvalOptions& options, const GenerationProgress& progress = {});

// Two runs differ only in the phase transform: the same autoencoder run,
// data and every other diffusion setting.
bool differ_only_in_phase_transform(const diffusion::DiffusionRun& a, const diffusion::DiffusionRun& b);

// results.md: Table 2 (rows at main_steps + real motion), Table 6 when any
// pair exists, and the sampling-steps table (time per motion, FID, accuracy).
std::string generation_markdown(const GenerationResults& results, const std::string& preamble);
// results.json: every value at full precision, NaN as null.
nlohmann::json generation_json(const GenerationResults& results);

}  // namespace funphase::eval
