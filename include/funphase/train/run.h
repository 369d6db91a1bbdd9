// An autoencoder run (FunPhase or Function AE): everything needed to
// reproduce, resume and use it, in the run folder layout of
// train/run_folder.h (kind "autoencoder").
//
//   RUN/config.json        the header, model architecture, training options, data source, seed
//   RUN/dataset_meta.json  dataset options and normalisation statistics (data/dataset.h)
//   RUN/skeletons.json     the training skeletons and their joint codes, stored so a
//                          checkpoint decodes identically on any machine
//   RUN/log.jsonl          one JSON object per logged step (loss terms, lr, step time, validation)
//   RUN/checkpoint.pt      model + optimizer + step (train/checkpoint.h), written atomically
//   RUN/metrics.json       final reconstruction metrics on the validation and test splits
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include <nlohmann/json_fwd.hpp>
#include <torch/types.h>

#include "funphase/data/dataset.h"
#include "funphase/data/loaders.h"
#include "funphase/data/sources.h"
#include "funphase/motion/skeleton.h"
#include "funphase/nn/config.h"
#include "funphase/nn/funphase_model.h"
#include "funphase/train/losses.h"
#include "funphase/train/run_folder.h"

namespace funphase::train {

struct TrainOptions {
  int64_t steps = 2000;           // optimizer steps in total (a resumed run continues to this)
  int64_t batch_size = 32;        // windows per step
  // AdamW peak learning rate. The paper's 1e-4 suits its long GPU runs; at
  // CPU budgets 1e-3 learns faster (docs/fidelity.md).
  double lr = 1e-3;
  double min_lr = 1e-6;           // end of the cosine schedule
  int64_t warmup_steps = 100;
  double weight_decay = 1e-4;
  double grad_clip = 0.5;         // max global gradient norm (paper: 0.5); <= 0: no clipping
  double query_time_fraction = 0.5;   // share of a window's frames decoded per step (>= 2 frames)
  double query_joint_fraction = 1.0;  // share of joints decoded per step (the rest keep the truth in FK)
  // Encoder input subsampling along time (paper supp. 7.1: windows are
  // "randomly subsample[d] along both temporal and graph dimensions"): each
  // step the encoder sees a random sorted subset of u·T frames (at least 2),
  // u ~ U[input_time_fraction_min, 1], the same subset for the whole batch.
  // What lets a model encode sparse keyframes (in-betweening, keyframe
  // conditioning); 1 = always the whole window.
  double input_time_fraction_min = 0.1;
  // Share of steps whose encoder sees the whole window all the same (0..1):
  // Table 1 encodes whole windows, in-betweening sparse ones.
  // 0.5 measured: Table 1 between always-whole and never-whole, Table 7
  // far ahead of always-whole (docs/fidelity.md).
  double input_whole_window_share = 0.5;
  // Decode at times drawn uniformly between the window's first and last
  // frame, against interpolated truth (train/query_targets.h), instead of
  // at a subset of its frames. On by default: what decoding at other rates
  // needs, at a small cost on the frames (docs/fidelity.md).
  bool continuous_query_times = true;
  // Speed augmentation: each training window is played at a speed drawn
  // uniformly from [1 - speed_augment, 1 + speed_augment] (data::WindowRef::
  // speed: stride frequency and travel scale together), so a gait seen at a
  // few speeds is learnt over a range of them. 0 = as recorded; below 0.5.
  double speed_augment = 0.0;
  // Share of training windows shown as their left-right mirror image
  // (data/mirror.h): 0.5 shows every recorded motion and its mirror image
  // equally often, twice the motion to learn from. 0 = as recorded; 0..1.
  // Needs joint names that say their side (every skeleton of the data).
  double mirror_augment = 0.0;
  // Residual dropout in every transformer block of the FunPhase network
  // (nn::FunPhaseImpl::set_dropout), training steps only; 0 = none. In
  // [0, 1). Each step with dropout seeds torch's generator from the run's
  // sampler, so a resumed run draws the same masks.
  double dropout = 0.0;
  // Build each step's batch on a second thread during the backward pass of the
  // step before it (train/batch_prefetch.h). Changes nothing a run computes, only
  // its speed, so it is not part of config.json: each invocation chooses
  // (the CLI's --prefetch). Worth it where a core is free.
  bool prefetch = false;
  int64_t val_every = 100;        // steps between validations (0: only at the end)
  int64_t val_windows = 64;       // validation windows, spread evenly over the val split
  int64_t checkpoint_every = 200; // steps between checkpoints (and always at the end)
  int64_t log_every = 10;         // steps between log.jsonl lines
  uint64_t seed = 0;              // initialisation, batch and query sampling
  // "fp32", or "bf16": the model's forward pass under autocast
  // (runtime/precision.h), losses and optimizer in float32.
  std::string precision = "fp32";
  LossWeights weights;
};

void to_json(nlohmann::json& j, const TrainOptions& o);
void from_json(const nlohmann::json& j, TrainOptions& o);
// Throws funphase::Error naming the option and its value when `o` cannot
// train (steps or batch < 1, a learning rate <= 0, a share outside [0, 1],
// a negative cadence or loss weight, min_lr above lr).
void validate(const TrainOptions& o);

struct RunConfig {
  nn::FunPhaseConfig model;
  TrainOptions train;
  // What `--data` named: one source per folder ("synthetic" for the
  // embedded set), names resolved (data/sources.h).
  std::vector<data::DataSource> sources;
  data::DatasetOptions dataset;
  // Fine-tuning: the run whose weights this one starts from (its model
  // config is this one's), and run_fingerprint of it when it started; "" = from scratch.
  // Stored as the config's parent, use "initial-weights".
  std::string init_run;
  std::string init_fingerprint;
};

namespace run_files {  // the autoencoder's own file (the common ones: train/run_folder.h)
inline constexpr const char* kSkeletons = "skeletons.json";
}  // namespace run_files

void save_run_config(const std::filesystem::path& dir, const RunConfig& config);
// Throws funphase::InputError naming the file when missing or malformed.
RunConfig load_run_config(const std::filesystem::path& dir);

// Skeletons with their joint codes ([J, joint_code_dim] float32).
struct SkeletonCodes {
  motion::Skeleton skeleton;
  torch::Tensor codes;
};
void save_skeletons(const std::filesystem::path& dir, const std::vector<SkeletonCodes>& skeletons);
std::vector<SkeletonCodes> load_skeletons(const std::filesystem::path& dir);

// The joint codes of every skeleton of a dataset, per the model config.
std::vector<SkeletonCodes> compute_skeleton_codes(const nn::FunPhaseConfig& config,
                                                  const std::vector<motion::Skeleton>& skeletons);

// The root normalisation of windows on `skeleton` (stats.root_of: its
// topology's, the pooled one for a skeleton the run never saw) as float32
// tensors [3] on `device`: normalised = (root_cm - mean) / std.
struct RootStats {
  torch::Tensor mean, std;
};
RootStats root_stats(const data::NormalizationStats& stats, const motion::Skeleton& skeleton,
                     torch::Device device = torch::kCPU);

// A trained model loaded for inference (eval mode, no gradients needed).
struct TrainedModel {
  std::filesystem::path dir;
  RunConfig config;
  data::DatasetMeta meta;
  std::vector<SkeletonCodes> skeletons;
  nn::FunPhase model{nullptr};
  torch::Device device{torch::kCPU};
  int64_t step = 0;
};

// Throws funphase::Error naming the run folder and what is missing.
TrainedModel load_trained_model(const std::filesystem::path& dir, torch::Device device);

// Index of the training skeleton with the same topology as `skeleton`;
// throws funphase::Error naming `source` when none matches.
int64_t match_skeleton(const TrainedModel& trained, const motion::Skeleton& skeleton, const std::string& source);
// Index of the first training skeleton named `name` (its data source's
// name, data/sources.h); throws funphase::Error listing the run's names.
int64_t skeleton_named(const TrainedModel& trained, const std::string& name);
// As match_skeleton, but for a run with heat-diffusion joint codes a
// skeleton it never trained on is added to trained.skeletons with codes
// computed for its graph (zero-shot use of a new skeleton), and its index
// returned. Throws funphase::Error naming `source` for an unseen skeleton
// and a Laplacian run (another graph's eigenvectors mean nothing to it), or
// when the codes cannot be computed.
int64_t skeleton_for(TrainedModel& trained, const motion::Skeleton& skeleton, const std::string& source);

}  // namespace funphase::train
