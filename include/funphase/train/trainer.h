// The autoencoder training loop: AdamW with warm-up + cosine schedule and
// random subsampling of the encoder's frames and the decoded query times and
// joints, run by the step driver (train/step_driver.h: gradient clipping,
// periodic validation, log.jsonl, atomic checkpoints and exact resume).
//
// Every random choice of step s (its windows, its query times and joints)
// comes from a generator seeded with (seed, s), so a resumed run draws
// exactly what the uninterrupted run would have drawn.
#pragma once

#include <cstdint>
#include <filesystem>
#include <functional>
#include <map>
#include <random>
#include <string>
#include <vector>

#include <torch/nn/module.h>
#include <torch/types.h>

#include "funphase/data/batch.h"
#include "funphase/data/dataset.h"
#include "funphase/train/batch_prefetch.h"
#include "funphase/train/query_targets.h"
#include "funphase/train/run.h"
#include "funphase/train/step_driver.h"

namespace funphase::train {

// Reconstruction quality of a set of windows, decoded at every frame and joint.
struct ReconstructionMetrics {
  double loss = 0;                // the training objective (all frames, all joints)
  double position_error_cm = 0;   // mean Euclidean joint position error after FK
  double rotation_error_rad = 0;  // mean geodesic angle of local joint rotations
  double root_error_cm = 0;       // mean Euclidean root position error
  int64_t windows = 0;
};

// Model input tensors of a batch (joint codes gathered per window).
nn::MotionInput model_input(const data::Batch& batch, const std::vector<SkeletonCodes>& skeletons);

// The loss inputs for decoding `batch` at frame indices `frames` [Q] and
// joints `joints` [Jq] (both int64, ascending), given the decoded output.
LossInputs loss_inputs(const data::Batch& batch, const nn::DecodeOutput& out, const torch::Tensor& frames,
                       const torch::Tensor& joints, const data::MotionDataset& dataset);
// The same for queries between frames: `targets` from query_targets().
LossInputs loss_inputs(const data::Batch& batch, const nn::DecodeOutput& out, const QueryTargets& targets,
                       const torch::Tensor& joints, const data::MotionDataset& dataset);

// Sums of joint errors over batches, for means over real joints and frames.
struct JointErrorSums {
  double position_cm = 0;   // Σ |FK(pred) - FK(true)| over real joints and frames
  double rotation_rad = 0;  // Σ geodesic angle of local rotations
  double joint_frames = 0;  // number of (real joint, frame) pairs summed

  // Adds one batch decoded at all frames and joints: `pred_positions` [B,T,J,3]
  // (LossTerms::pred_positions), `pred_rot6d` [B,T,J,6].
  void add(const data::Batch& batch, const torch::Tensor& pred_positions, const torch::Tensor& pred_rot6d);
  double mean_position_cm() const { return position_cm / joint_frames; }
  double mean_rotation_rad() const { return rotation_rad / joint_frames; }
};

// What one batch of windows decodes to, for score_windows: the decode at
// every frame and joint, root normalised as the model outputs it; and the
// model's own training objective where it is not FunPhase's loss (DeepPhase's
// reconstruction MSE), undefined for funphase_loss with the given weights.
struct BatchDecode {
  nn::DecodeOutput decoded;
  torch::Tensor loss;
};

// The one scoring pass every autoencoder's evaluation shares: the windows of
// `refs` in batches of `batch_size`, each decoded by `decode`, scored by FK
// joint positions, local rotations and the root (cm, rad), as means over
// real joints and frames. `module` is in eval mode, without gradients, for
// the pass, and is put back in training mode if it was.
ReconstructionMetrics score_windows(torch::nn::Module& module, const data::MotionDataset& dataset,
                                    const std::vector<data::WindowRef>& refs, const LossWeights& weights,
                                    torch::Device device, int64_t batch_size,
                                    const std::function<BatchDecode(const data::Batch&)>& decode);

// Decodes every window of `refs` at all frames and joints and averages the
// metrics (batches of `batch_size`).
ReconstructionMetrics evaluate_reconstruction(nn::FunPhase& model, const data::MotionDataset& dataset,
                                              const std::vector<SkeletonCodes>& skeletons,
                                              const std::vector<data::WindowRef>& refs, const LossWeights& weights,
                                              torch::Device device, int64_t batch_size = 32);

// Laplacian eigenvectors of different graphs have unrelated signs and
// orders, so a joint's code would mean nothing across skeletons; the paper
// uses heat diffusion from shared random probes for sets of graphs (supp.
// 7.1). Throws funphase::Error (asking for --joint-code heat) when `model`
// uses the Laplacian code and `skeletons` are of more than one topology.
// train_autoencoder checks it for new runs.
void check_joint_code(const nn::FunPhaseConfig& model, const std::vector<motion::Skeleton>& skeletons);

// The windows training draws from, grouped by source (the clips' skeleton
// name, data/sources.h), so that every source gets its weight's share of a
// batch whatever its clip count: a 4-clip chicken beside 2,000 human clips.
class TrainingWindows {
 public:
  // `weights`: source name -> relative share (> 0); a source not named
  // weighs 1. Sources without train windows are left out.
  TrainingWindows(const data::MotionDataset& dataset, const std::vector<data::WindowRef>& train_refs,
                  const std::map<std::string, double>& weights = {});
  // One window: with one source uniformly over all of them (one draw of
  // `rng`, as runs drew before sources existed); with several a source by
  // its share (one draw), then one of its windows uniformly (another).
  data::WindowRef draw(std::mt19937_64& rng) const;
  const std::vector<std::string>& sources() const { return names_; }
  // Per source of sources(): its share of a batch (they sum to 1).
  const std::vector<double>& shares() const { return shares_; }

 private:
  std::vector<std::string> names_;
  std::vector<double> shares_, cumulative_;
  std::vector<std::vector<data::WindowRef>> refs_;
};

// One training step's windows: opt.batch_size refs drawn from `windows`,
// each played at a speed from [1 - opt.speed_augment, 1 + opt.speed_augment]
// and mirrored with probability opt.mirror_augment when those are on
// (nothing is drawn for an augmentation that is off, so such runs sample as
// before). Shared by the autoencoder and DeepPhase trainers.
std::vector<data::WindowRef> draw_training_windows(const data::MotionDataset& dataset, const TrainingWindows& windows,
                                                   const TrainOptions& opt, std::mt19937_64& rng);
// The training steps' batches: draw_training_windows' windows built on
// `device`, each on a background thread ahead of its step when opt.prefetch
// (train/batch_prefetch.h). `dataset`, `windows` and `opt` must outlive it.
BatchPrefetcher training_batches(const data::MotionDataset& dataset, const TrainingWindows& windows,
                                 const TrainOptions& opt, torch::Device device);
// Before a run starts: throws funphase::Error naming the skeleton and why
// when opt.mirror_augment > 0 and a skeleton with train windows cannot be
// mirrored. Returns a line for the user ("" when mirroring is off): the
// share, and per topology its joint pairs and the largest angle between a
// joint's mean local rotation and its partner's mirrored (what the mirror
// map rests on).
std::string check_mirroring(const TrainOptions& opt, const data::MotionDataset& dataset);
// The same from every source alike (weights 1).
std::vector<data::WindowRef> draw_training_windows(const data::MotionDataset& dataset,
                                                   const std::vector<data::WindowRef>& train_refs,
                                                   const TrainOptions& opt, std::mt19937_64& rng);

// The metrics as metrics.json writes them.
nlohmann::json metrics_json(const ReconstructionMetrics& m);

// The step driver's options for a run of `opt` in folder `dir` (its
// checkpoint.pt and log.jsonl); `label` and `what` name it in progress and
// errors. Shared by the autoencoder and DeepPhase trainers.
DriverOptions driver_options(const TrainOptions& opt, const std::filesystem::path& dir, std::string label,
                             std::string what);

struct TrainResult {
  int64_t first_step = 0;     // 0, or where a resumed run continued
  int64_t steps_done = 0;     // optimizer steps taken by this call
  double windows_per_second = 0;
  ReconstructionMetrics val;  // at the end
  int64_t prefetched_batches = 0;  // steps whose batch was built ahead (TrainOptions::prefetch)
};

// Reconstruction metrics of a model on a set of windows.
using WindowEvaluator = std::function<ReconstructionMetrics(const std::vector<data::WindowRef>&)>;

// The tail every autoencoder trainer shares: runs `hooks` (step and
// schedule set) through the driver, validating with `evaluate` on
// opt.val_windows windows spread over the val split, then scores the final
// model on 4·val_windows test windows and writes metrics.json (with
// `extra` keys beside "step", "val", "test", "train_windows_per_second").
TrainResult run_autoencoder_steps(const DriverOptions& driver, DriverHooks hooks, torch::nn::Module& model,
                                  torch::optim::Optimizer& optimizer, int64_t first_step, const TrainOptions& opt,
                                  const data::MotionDataset& dataset, const std::filesystem::path& dir,
                                  const WindowEvaluator& evaluate, nlohmann::json extra = nlohmann::json::object());

// Trains `config` on `dataset` into run folder `dir`. With `resume`, the
// run's checkpoint is loaded and training continues at the next step (the
// config must be the run's own). Writes config, dataset meta, skeletons,
// log.jsonl and checkpoints. Progress, a line about the run and warnings go
// to `reporting` (stderr where it has no callbacks). In a data-parallel group
// (default_process_group()) only the primary writes and scores the run; the
// other processes return after the last step with an empty `val`.
TrainResult train_autoencoder(const RunConfig& config, const data::MotionDataset& dataset,
                              const std::filesystem::path& dir, torch::Device device, bool resume,
                              const Reporting& reporting = {});

}  // namespace funphase::train
