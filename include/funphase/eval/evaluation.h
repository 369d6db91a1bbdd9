// The autoencoder comparison of the paper (Table 1: reconstruction; Table 7:
// keyframe in-betweening) for any set of trained runs on one dataset, on
// exactly the same held-out clips for every run. docs/evaluation.md
// describes the procedure and the files written.
#pragma once

#include <cstdint>
#include <functional>
#include <map>
#include <string>
#include <vector>

#include <nlohmann/json_fwd.hpp>

#include "funphase/data/clip.h"
#include "funphase/data/dataset.h"
#include "funphase/eval/methods.h"
#include "funphase/eval/metrics.h"

namespace funphase::eval {

struct EvalOptions {
  data::Split split = data::Split::Test;  // the split of every run the clips must be in
  int64_t max_clips = 0;                  // > 0: at most this many clips, spread evenly
  std::vector<std::string> foot_patterns; // empty: auto_foot_patterns of the first clip
  MetricOptions metrics;
  std::vector<int64_t> keyframe_distances{25, 15, 10, 5};  // Table 7 (paper: 25, 15, 10, 5)
  int64_t inbetween_window = 50;          // frames at the run's rate (paper: 50)
  int64_t inbetween_max_windows = 512;
  bool inbetween = true;                  // compute Table 7 at all
};

// The dataset options that cut freshly loaded clips as every run saw them:
// data::split_clips_in_time(clips, runs_cut(methods)) leaves them whole for
// runs split by clip and cuts them for runs trained with split_in_time.
// Throws funphase::Error naming two runs whose cuts differ (one split in
// time and one by clip, or other val / test shares), as their test frames
// would not be the same.
data::DatasetOptions runs_cut(const std::vector<Method*>& methods);

// The clips to evaluate: indices of `clips` that are in `split` for every
// method (no run trained on them), then at most `max_clips` of those, spread
// evenly. Throws funphase::Error naming the runs when none is left.
std::vector<int64_t> common_clips(const std::vector<Method*>& methods, const std::vector<data::Clip>& clips,
                                  data::Split split, int64_t max_clips);

struct MetricRow {
  std::string label;                    // "FunPhase-32C", "PCA-128", "Ground truth"
  std::string run;                      // run folder ("" for ground truth, SLERP and PCA)
  std::map<std::string, double> values; // metric name -> value (NaN: undefined)
  int64_t code_numbers = 0;             // Method::code_numbers (0: ground truth)
};

struct InbetweenRowOut {
  std::string label;                    // "SLERP", "Function AE-32C", "FunPhase-32C"
  std::string run;
  std::vector<double> position_cm;      // per keyframe distance
  std::vector<double> rotation_rad;
  int64_t windows = 0;
};

struct EvalResults {
  std::vector<MetricInfo> metrics;      // columns, in reconstruction_metrics order
  std::vector<MetricRow> reconstruction;  // one row per method, in the order given (PCA rows are methods too)
  MetricRow ground_truth;               // physical metrics of the reference clips
  std::vector<std::string> clips;       // names of the evaluated clips
  int64_t frames = 0;                   // reference frames evaluated, all clips
  double seconds_of_motion = 0;
  std::vector<std::string> feet;        // foot joint names (first clip's skeleton)
  std::vector<int64_t> keyframe_distances;
  std::vector<InbetweenRowOut> inbetween;  // SLERP first, then the methods with a FunPhase model
  std::string inbetween_note;           // why a run has no in-betweening row ("" when all have)
};

// Progress callback: (what, done, total).
using ProgressFn = std::function<void(const std::string&, int64_t, int64_t)>;

// Runs Table 1 (and Table 7 when options.inbetween) for `methods` on
// `clips[i]` for i in `selected`. Reconstruction: every clip whole, at its
// own frame rate, through each method's overlapping windows. In-betweening:
// train::evaluate_inbetween on non-overlapping windows of the same clips.
EvalResults evaluate(const std::vector<Method*>& methods, const std::vector<data::Clip>& clips,
                     const std::vector<int64_t>& selected, const EvalOptions& options,
                     const ProgressFn& progress = {});

// results.md: the two tables (values rounded for reading) and what they were computed on.
std::string results_markdown(const EvalResults& results, const std::string& preamble);
// results.json: every value at full precision, NaN as null.
nlohmann::json results_json(const EvalResults& results);

// Table 1's columns: position_cm, rotation_rad, npss, foot_sliding, penetration_cm, acl.
const std::vector<std::string>& table1_columns();

}  // namespace funphase::eval
