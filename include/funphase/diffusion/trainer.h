// A diffusion run: the phase-manifold diffusion model trained on the frozen
// encodings of an autoencoder run (paper §4.2, supp. §7.2), in the run folder
// layout of train/run_folder.h (kind "diffusion", its parent the autoencoder
// run, use "encoder").
//
//   DRUN/config.json        the header, diffusion config (model + training, seed), the data
//                           sources, the class (style) names
//   DRUN/latent_stats.json  per-(channel, component) token mean / std of the training windows
//   DRUN/log.jsonl          one JSON object per logged step: loss, lr, EMA decay, step time
//   DRUN/checkpoint.pt      model + EMA model + optimizer + step (train/checkpoint.h), atomic
//   DRUN/metrics.json       final mean training loss of the last logged steps, parameter count
//
// Training (every step, batch_size windows drawn from the train split):
// z_0 = standardised tokens of the window's full encoding; t ~ U{1..T};
// ε ~ N(0, I); loss = mean over the batch of min-SNR-γ weight · ‖v̂ − v‖² /
// (C·D); AdamW, linear warm-up then constant lr, gradient clipping, EMA.
// Conditioning, per sample: the class is replaced by the null class with
// probability class_drop (and always for windows without a label); with
// probability context_drop there is no partial-motion context, otherwise
// the frozen encoder sees one partial view of the window, chosen per step
// (the same kind for the whole batch, equally likely):
//   prefix:    the first L frames, L ~ U{max(2, W/4) .. W−1} (what long
//              generation conditions each window on: its overlap with the
//              previous one);
//   keyframes: frames k with (k + o) mod K = 0 plus the last frame,
//              K ~ U{2 .. max(2, W/3)}, o ~ U{0 .. K−1} (generation from
//              sparse keyframes);
//   joints:    every frame of a random subset of u·J joints (at least one),
//              u ~ U[0.2, 0.8], with the root trajectory (body completion).
// All random draws of step s come from train::step_rng(seed, s): a resumed
// run continues exactly as the uninterrupted one.
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include <nlohmann/json_fwd.hpp>
#include <torch/types.h>

#include "funphase/data/dataset.h"
#include "funphase/data/sources.h"
#include "funphase/diffusion/config.h"
#include "funphase/diffusion/phase_transform.h"
#include "funphase/train/run.h"
#include "funphase/train/step_driver.h"

namespace funphase::diffusion {

struct DiffusionRunConfig {
  DiffusionConfig diffusion;
  std::string ae_run;          // the autoencoder run folder (absolute path): the config's parent
  std::string ae_fingerprint;  // train::run_fingerprint(ae_run) when this run was created; checked on load
  // What it trains on (data/sources.h): the autoencoder's sources unless
  // --data names others. A run written before sources existed reads as one
  // source (its data_path, data_format, label_pattern).
  std::vector<data::DataSource> sources;
  // Class names, index = class id: the values of the label the preset's
  // train.label_kind names ("style": the autoencoder run's label vocabulary;
  // "skeleton": the autoencoder's skeleton names, see skeleton_label_meta).
  std::vector<std::string> classes;
};

namespace diffusion_files {  // the diffusion run's own file (the common ones: train/run_folder.h)
inline constexpr const char* kLatentStats = "latent_stats.json";
}  // namespace diffusion_files

// (load_diffusion_run_config also checks that the autoencoder run is the one
// it was trained on: train::check_parent_run.)
void save_diffusion_run_config(const std::filesystem::path& dir, const DiffusionRunConfig& config);
// Throws funphase::InputError naming the file when missing or malformed, or
// when the folder is not a diffusion run.
DiffusionRunConfig load_diffusion_run_config(const std::filesystem::path& dir);

struct DiffusionTrainResult {
  int64_t first_step = 0;    // 0, or where a resumed run continued
  int64_t steps_done = 0;
  double final_loss = 0;     // mean loss of the last min(50, steps) steps of this call
  int64_t parameters = 0;
};

// The label kind of a skeleton-conditioned run (the paper's species
// conditioning on the Zoo, Table 3): train.label_kind "skeleton".
inline constexpr const char* kSkeletonLabel = "skeleton";

// The dataset meta diffusion training reads `clips` with: the autoencoder's.
// For `label_kind` "skeleton" it also labels every clip with the name of the
// autoencoder skeleton it is read on (the one of the same name, else of the
// same topology; a clip matching none stays unlabelled, the null class) and
// sets that label's vocabulary to the autoencoder's skeleton names, sorted,
// so that every class is a body the autoencoder decodes.
data::DatasetMeta diffusion_dataset_meta(const train::TrainedModel& ae, const std::string& label_kind,
                                         std::vector<data::Clip>& clips);

// Tokens (raw, not standardised) of every window of `refs`: [n, C, D].
torch::Tensor encode_window_tokens(train::TrainedModel& ae, const data::MotionDataset& dataset,
                                   const std::vector<data::WindowRef>& refs, bool phase_transform,
                                   int64_t batch_size = 64);

// Trains into `dir`. `config.diffusion.model` gets tokens / token_dim /
// classes from `ae` and the dataset here (the given values are ignored on a
// fresh run). `dataset` must have been built with the autoencoder's options
// and statistics (MotionDataset(clips, ae.meta.options, &ae.meta)). With
// `resume`, the run's config must be the one stored (only steps may grow).
// Progress, lines about the run and warnings go to `reporting` (stderr by
// default).
DiffusionTrainResult train_diffusion(DiffusionRunConfig config, train::TrainedModel& ae,
                                     const data::MotionDataset& dataset, const std::filesystem::path& dir,
                                     torch::Device device, bool resume, const train::Reporting& reporting = {});

}  // namespace funphase::diffusion
