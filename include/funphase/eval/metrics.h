// Motion metrics behind one interface: reconstruction errors against a
// reference (joint position, geodesic rotation, NPSS) and physical
// plausibility of a motion on its own (foot sliding, foot-skate ratio, foot
// penetration, ACL, coherence). docs/metrics.md gives every formula.
//
// A metric is evaluated over a set of motions: start() gives an accumulator,
// add() feeds it one motion (and its reference, for metrics that need one),
// value() is the metric over everything added. Most metrics are ratios of
// sums over all motions (SummedMetric); set-level metrics (FID, diversity)
// implement Metric/MetricAccumulator directly.
//
// Usage:
//   auto metrics = eval::reconstruction_metrics();
//   auto acc = metrics[0]->start();
//   acc->add(eval::make_motion(predicted_clip, feet), &reference_motion);
//   double cm = acc->value();
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include <torch/types.h>

#include "funphase/data/clip.h"
#include "funphase/motion/skeleton.h"

namespace funphase::eval {

enum class Direction { LowerIsBetter, HigherIsBetter };

struct MetricInfo {
  std::string name;      // machine name, the key in results.json: "position_cm"
  std::string title;     // column header: "Position (cm)"
  std::string units;     // "cm", "rad", "m/s^2", "ratio", "" (dimensionless)
  Direction direction = Direction::LowerIsBetter;
  bool needs_reference = false;  // compares against a reference motion
};

// One motion as the metrics read it. Everything float64 on the CPU.
struct Motion {
  double fps = 0;                 // frames per second, > 0
  torch::Tensor positions;        // [T, J, 3] global joint positions, cm, Y up (joint 0 = root)
  torch::Tensor local_rotations;  // [T, J, 3, 3] local joint rotations (the root's is global)
  std::vector<int64_t> feet;      // joints the foot metrics use (toes / paws)
  // Height (cm) of the ground plane that penetration is measured against: a
  // property of the scene, so a reconstruction is given its reference's.
  double ground_cm = 0;

  int64_t num_frames() const { return positions.defined() ? positions.size(0) : 0; }
};

// Builds a Motion from a clip: forward kinematics in float64. `ground_cm`
// defaults to the lowest height any of `feet` reaches in the clip (0 when
// `feet` is empty). Throws funphase::Error for an invalid clip or a foot
// index outside the skeleton.
Motion make_motion(const data::Clip& clip, const std::vector<int64_t>& feet);
Motion make_motion(const data::Clip& clip, const std::vector<int64_t>& feet, double ground_cm);

// The lowest height (cm) any of `feet` reaches over all frames of `positions`
// [T, J, 3]. The ground plane of a clip for penetration and the contact
// height reference of the CAMDM and GMD foot metrics.
double lowest_foot_height(const torch::Tensor& positions, const std::vector<int64_t>& feet);

// The foot joints of `skeleton`: find_foot_joints with `patterns` (empty:
// motion::default_foot_patterns()). Throws funphase::Error naming the
// skeleton's first joints when nothing matches.
std::vector<int64_t> select_feet(const motion::Skeleton& skeleton, const std::vector<std::string>& patterns = {});
// Foot name patterns for clips like `clip`: the default patterns, plus
// "hand" when the joints named *hand are paws, i.e. walk on the ground like
// the feet (a quadruped whose front feet are named like hands, as the MANN
// dog's LeftHand/RightHand). Decided from the motion, not the names alone: a
// human's hands hang far above the ground, a dog's front paws do not. Hands
// count as paws when their median height above the lowest foot height is at
// most 2 x the feet's median height above it + 5 cm.
std::vector<std::string> auto_foot_patterns(const data::Clip& clip);

class MetricAccumulator {
 public:
  virtual ~MetricAccumulator() = default;
  // `reference` must be given (same frame count and joints) when the
  // metric's info().needs_reference; it is ignored otherwise.
  virtual void add(const Motion& motion, const Motion* reference) = 0;
  // The metric over every motion added; NaN when it is undefined (nothing
  // added, or a ratio whose denominator is 0).
  virtual double value() const = 0;
};

class Metric {
 public:
  virtual ~Metric() = default;
  virtual const MetricInfo& info() const = 0;
  virtual std::unique_ptr<MetricAccumulator> start() const = 0;
};

// A metric that is a function of sums over motions: parts() of each motion
// are added element-wise, combine() turns the totals into the value (e.g.
// Σ error / Σ count). Pooling sums rather than averaging per-motion values
// weights every frame alike, however long its clip.
class SummedMetric : public Metric {
 public:
  explicit SummedMetric(MetricInfo info) : info_(std::move(info)) {}
  const MetricInfo& info() const override { return info_; }
  std::unique_ptr<MetricAccumulator> start() const override;
  virtual std::vector<double> parts(const Motion& motion, const Motion* reference) const = 0;
  virtual double combine(const std::vector<double>& sums) const = 0;

 private:
  MetricInfo info_;
};

// Thresholds and windows of the metrics (defaults as in docs/metrics.md).
struct MetricOptions {
  double sliding_contact_cm = 1.0;        // CAMDM: toe within 1 cm of the lowest toe height
  double skate_height_cm = 5.0;           // GMD/ACMDM: foot below 5 cm on both frames
  double skate_speed_cm_s = 50.0;         // ... and moving faster than 0.5 m/s horizontally
  double npss_segment_seconds = 2.0;      // NPSS on consecutive segments of this length
};

// The reconstruction table's metrics, in order: position_cm, rotation_rad,
// npss, foot_sliding, foot_skate, penetration_cm, acl, coherence.
std::vector<std::unique_ptr<Metric>> reconstruction_metrics(const MetricOptions& options = {});
// One of them by name; throws funphase::Error listing the names.
std::unique_ptr<Metric> make_metric(const std::string& name, const MetricOptions& options = {});

// Evaluates `metric` over motions[i] against references[i] (references may
// be empty when the metric needs none).
double evaluate(const Metric& metric, const std::vector<Motion>& motions, const std::vector<Motion>& references = {});

// --- The formulas, on tensors (float64), exposed for tests and reuse. ---

// NPSS parts of one pair of sequences [T, F] (time first): per feature f,
// P = |FFT(x_f)|² over all T bins (DC included), p = P / ΣP, EMD_f =
// Σ_k |cumsum(p_pred)_k − cumsum(p_ref)_k|; returns {Σ_f EMD_f·W_f, Σ_f W_f}
// with W_f = ΣP_ref,f (the reference's total power). NPSS = first / second.
// Features whose reference and prediction are both all zero are skipped.
std::pair<double, double> npss_sums(const torch::Tensor& predicted, const torch::Tensor& reference);
// The same with Re(FFT)² instead of |FFT|² (LaFAN1's fast_npss): NOT the
// metric, kept so a test can show the two differ.
std::pair<double, double> npss_sums_real_part(const torch::Tensor& predicted, const torch::Tensor& reference);

// Mean acceleration magnitude of positions [T, J, 3] (cm) at `fps`, in m/s²:
// mean over t = 1..T-2 and all joints of ‖p[t+1] − 2p[t] + p[t−1]‖·fps²/100.
// Returns {sum, count}.
std::pair<double, double> acceleration_sums(const torch::Tensor& positions, double fps);

}  // namespace funphase::eval
