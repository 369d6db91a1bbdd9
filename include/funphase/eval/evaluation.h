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
  bool superres = true;                   // compute the super-resolution table (where a clip allows it)
};

// The dataset options that cut freshly loaded clips as every run saw them:
// data::split_clips_in_time(clips, runs_cut(methods)) leaves them whole for
// runs split by clip and cuts them for runs trained with split_in_time.
// Throws funphase::Error naming two runs whose cuts differ (one split in
// time and one by clip, or other val / test shares), as their test frames
// would not be the same.
data::DatasetOptions runs_cut(const std::vector<Method*>& methods);

// The frame rate Table 1 is scored at: the one Method::model_fps() of every
// method that has one (> 0), or 0 when every method works at each clip's own
// rate. Throws funphase::Error naming two runs and both their rates when
// their rates differ. (A method at each clip's own rate beside runs at rate
// r is accepted here; evaluate() then requires every evaluated clip to be
// at r.)
double runs_fps(const std::vector<Method*>& methods);

// The clips to evaluate: indices of `clips` that are in `split` for every
// method (no run trained on them), then at most `max_clips` of those, spread
// evenly. Throws funphase::Error naming the runs when none is left.
std::vector<int64_t> common_clips(const std::vector<Method*>& methods, const std::vector<data::Clip>& clips,
                                  data::Split split, int64_t max_clips);

// `funphase eval --split all`: every clip, whatever split any run would give
// it (new recordings no run saw; the caller vouches for that), then at most
// `max_clips` of them spread evenly as common_clips spreads them. Throws
// funphase::Error when `clips` is empty.
std::vector<int64_t> every_clip(const std::vector<data::Clip>& clips, int64_t max_clips);

struct MetricRow {
  std::string label;                    // "FunPhase-32C", "PCA-128", "Ground truth"
  std::string run;                      // run folder ("" for ground truth, SLERP and PCA)
  std::map<std::string, double> values; // metric name -> value (NaN: undefined)
  int64_t code_numbers = 0;             // Method::code_numbers (0: ground truth)
  // per_clip_columns() metric -> its value on each evaluated clip alone, in
  // EvalResults::clips order (empty for the ground truth). A table's mean
  // hides which clips carry it; these say.
  std::map<std::string, std::vector<double>> per_clip;
};

struct InbetweenRowOut {
  std::string label;                    // "SLERP", "Function AE-32C", "FunPhase-32C"
  std::string run;
  std::vector<double> position_cm;      // per keyframe distance
  std::vector<double> rotation_rad;
  int64_t windows = 0;
};

// One row of the super-resolution table: a method reconstructing clips whose
// own rate is m x the runs' rate (m >= 2) at that higher rate.
struct SuperResRow {
  std::string label;
  std::string run;                      // "" for PCA rows
  int64_t code_numbers = 0;
  bool resampled = false;               // reconstructed at the runs' rate and resampled (!decodes_any_rate)
  double seen_position_cm = 0;          // frames on the runs' grid (index % m == 0)
  double unseen_position_cm = 0;        // the frames between them
  double unseen_over_seen = 0;          // unseen / seen; NaN when seen is 0 (or either is undefined)
  double acl = 0;                       // m/s², at the clips' own rate
  double acl_over_truth = 0;            // acl / the ground truth's (NaN when that is 0)
};

struct SuperResResults {
  double fps = 0;                       // the runs' rate (the grid of seen frames); 0: each clip's own
  std::vector<double> clip_fps;         // distinct own rates of the clips used, ascending
  std::vector<int64_t> multiples;       // distinct m = clip rate / runs' rate, ascending
  std::vector<std::string> clips;       // names of the clips used (those at a multiple m >= 2)
  int64_t frames = 0;                   // frames scored at the clips' rates, all clips
  int64_t seen_frames = 0, unseen_frames = 0;
  double ground_truth_acl = 0;          // the reference clips' ACL at their own rate
  std::vector<SuperResRow> rows;        // one per method, in the order given
  std::string note;                     // why there is no table ("" when there is one)
};

struct EvalResults {
  std::vector<MetricInfo> metrics;      // columns, in reconstruction_metrics order
  double fps = 0;                       // the rate Table 1 is scored at (runs_fps); 0: each clip's own
  std::vector<MetricRow> reconstruction;  // one row per method, in the order given (PCA rows are methods too)
  MetricRow ground_truth;               // physical metrics of the reference clips
  std::vector<std::string> clips;       // names of the evaluated clips
  std::vector<int64_t> clip_frames;     // frames scored on each of them (at the Table 1 rate)
  int64_t frames = 0;                   // reference frames evaluated, all clips
  double seconds_of_motion = 0;
  std::vector<std::string> feet;        // foot joint names (first clip's skeleton)
  std::vector<int64_t> keyframe_distances;
  std::vector<InbetweenRowOut> inbetween;  // SLERP first, then the methods with a FunPhase model
  std::string inbetween_note;           // why a run has no in-betweening row ("" when all have)
  SuperResResults superres;             // the super-resolution table (options.superres)
};

// Progress callback: (what, done, total).
using ProgressFn = std::function<void(const std::string&, int64_t, int64_t)>;

// Runs Table 1 (and Table 7 when options.inbetween, the super-resolution
// table when options.superres) for `methods` on `clips[i]` for i in
// `selected`. Reconstruction: every clip whole, resampled to the methods'
// own rate (runs_fps; data::resample) and reconstructed and scored there,
// through each method's overlapping windows. Super-resolution: the clips
// whose own rate is an integer multiple m >= 2 of that rate, reconstructed
// at their own rate; position error on the frames of the runs' grid (index
// % m == 0) and on the others, ACL at the clips' rate. In-betweening:
// train::evaluate_inbetween on non-overlapping windows of the same clips.
// Throws funphase::Error when a method that works at each clip's own rate
// is given a clip at another rate than the other runs'.
EvalResults evaluate(const std::vector<Method*>& methods, const std::vector<data::Clip>& clips,
                     const std::vector<int64_t>& selected, const EvalOptions& options,
                     const ProgressFn& progress = {});

// results.md: the tables (values rounded for reading) and what they were computed on.
std::string results_markdown(const EvalResults& results, const std::string& preamble);
// results.json: every value at full precision, NaN as null.
nlohmann::json results_json(const EvalResults& results);

// Table 1's columns: position_cm, rotation_rad, npss, foot_sliding, penetration_cm, acl.
const std::vector<std::string>& table1_columns();

// The metrics also reported clip by clip (MetricRow::per_clip): position_cm, rotation_rad.
const std::vector<std::string>& per_clip_columns();

}  // namespace funphase::eval
