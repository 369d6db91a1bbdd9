// DeepPhase (PAE) runs: training through the project's data pipeline, the
// run folder, and whole clips through a trained PAE (reconstruction, per-frame
// phase manifold). The network is nn/deepphase.h; docs/deepphase.md says how
// this baseline differs from the original.
//
// A DeepPhase run folder holds the same files as a FunPhase run (run.h), in
// the layout of train/run_folder.h with kind "deepphase":
//   config.json        {"kind": "deepphase", "format_version", "model": DeepPhaseConfig (resolved),
//                       "train": {...}, "data": {...}}
//   dataset_meta.json  dataset options and normalisation statistics
//   skeletons.json     the training skeletons (no joint codes: the PAE has none)
//   log.jsonl, checkpoint.pt, metrics.json (val / test position and rotation error after FK)
// train::load_trained_model refuses such a folder with a one-line error; use
// RunFolder(dir).kind() to pick the loader.
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include <nlohmann/json_fwd.hpp>
#include <torch/types.h>

#include "funphase/data/clip.h"
#include "funphase/data/dataset.h"
#include "funphase/motion/skeleton.h"
#include "funphase/nn/deepphase.h"
#include "funphase/train/run.h"
#include "funphase/train/trainer.h"

namespace funphase::train {

struct DeepPhaseRunConfig {
  nn::DeepPhaseConfig model;  // resolved (joints, frames, fps) once training has started
  // Used: steps, batch_size, lr, min_lr, warmup_steps, weight_decay,
  // grad_clip, val_every, val_windows, checkpoint_every, log_every, seed.
  // The FunPhase-only fields (query / input fractions, loss weights) are
  // ignored and not written.
  TrainOptions train;
  // What `--data` named: one source per folder ("synthetic" for the
  // embedded set), names resolved (data/sources.h).
  std::vector<data::DataSource> sources;
  data::DatasetOptions dataset;
};

void save_deepphase_run_config(const std::filesystem::path& dir, const DeepPhaseRunConfig& config);
// Throws funphase::InputError naming the file when missing, malformed or not
// a DeepPhase run.
DeepPhaseRunConfig load_deepphase_run_config(const std::filesystem::path& dir);

// Fills config.model's joints / frames / fps from the dataset: joints =
// dataset.max_joints(), frames = window_frames, fps = the dataset's rate
// (options.fps, or the clips' common rate when it keeps native rates).
// Throws funphase::Error when the clips have different rates and no fps is
// set, or when a size already set disagrees with the data.
void resolve_deepphase_config(nn::DeepPhaseConfig& model, const data::MotionDataset& dataset);

// The PAE's input and target for a batch: [B, 6J+3, T] from Batch.rot6d and
// Batch.root_normalized (data/batch.h).
torch::Tensor deepphase_batch_features(const data::Batch& batch);

// DeepPhase's loss: the MSE between `reconstruction` and `target` [B,F,T],
// over the features of real joints (batch.joint_mask) and the root.
torch::Tensor deepphase_loss(const torch::Tensor& reconstruction, const torch::Tensor& target,
                             const torch::Tensor& joint_mask);

// Reconstructs every window of `refs` and averages: loss (the MSE above),
// position error after FK (cm), geodesic rotation error (rad) and root error
// (cm), exactly as evaluate_reconstruction does for FunPhase.
ReconstructionMetrics evaluate_deepphase(nn::DeepPhase& model, const data::MotionDataset& dataset,
                                         const std::vector<data::WindowRef>& refs, torch::Device device,
                                         int64_t batch_size = 32);

// Trains `config` on `dataset` into `dir` (AdamW, warm-up + cosine schedule,
// gradient clipping, log.jsonl, atomic checkpoints, metrics.json). With
// `resume` the run's checkpoint is loaded and training continues at the next
// step, drawing exactly what the uninterrupted run would have drawn. Sizes
// left 0 in config.model are resolved from the dataset first. Progress, a
// line about the run and warnings go to `reporting` (stderr by default).
TrainResult train_deepphase(DeepPhaseRunConfig config, const data::MotionDataset& dataset,
                            const std::filesystem::path& dir, torch::Device device, bool resume,
                            const Reporting& reporting = {});

// A trained PAE loaded for inference (eval mode).
struct TrainedDeepPhase {
  std::filesystem::path dir;
  DeepPhaseRunConfig config;
  data::DatasetMeta meta;
  std::vector<motion::Skeleton> skeletons;  // the training skeletons
  nn::DeepPhase model{nullptr};
  torch::Device device{torch::kCPU};
  int64_t step = 0;

  // "DeepPhase-<M>C", e.g. "DeepPhase-32C" (the paper's row naming).
  std::string label() const;
  // The frame rate the PAE works at (config.model.fps).
  double fps() const { return config.model.fps; }
  int64_t window_frames() const { return config.model.frames; }
};

// Throws funphase::Error naming `dir` and what is missing or wrong (not a
// folder, not a DeepPhase run, missing checkpoint, other architecture).
TrainedDeepPhase load_trained_deepphase(const std::filesystem::path& dir, torch::Device device);

// The whole of `clip` through the PAE: the clip is resampled to fps(), cut
// into windows overlapping by half (the last one ending at the last frame; a
// clip shorter than a window is padded by repeating its last frame), each
// canonicalised, reconstructed and turned back to world space, then blended
// with raised-cosine weights (6D rotations averaged and re-orthonormalised,
// the root linearly) so there are no seams. Returns a clip at fps() with the
// same frame count as `clip` resampled to fps(), and `clip`'s skeleton,
// name and labels. Throws funphase::Error naming the clip when its skeleton
// matches none of the run's.
data::Clip deepphase_reconstruct_clip(TrainedDeepPhase& trained, const data::Clip& clip);

// Per-frame phase parameters: for every frame of `clip` at fps() a window
// centred on it (frame n = N/2 of the window; frames beyond the clip repeat
// the edge frames) is encoded. Each tensor is [T, M]; frequency in Hz, shift
// in cycles ∈ [−0.5, 0.5) (the phase at the window's centre time t = 0).
struct DeepPhaseFrames {
  torch::Tensor shift, amplitude, frequency, offset;
};
DeepPhaseFrames deepphase_encode_frames(TrainedDeepPhase& trained, const data::Clip& clip,
                                        int64_t batch_windows = 64);

// The per-frame phase manifold [T, 2M]: per channel (a·sin 2πs, a·cos 2πs),
// interleaved (sin_0, cos_0, sin_1, ...), as train::phase_manifold.
torch::Tensor deepphase_phase_manifold(TrainedDeepPhase& trained, const data::Clip& clip,
                                       int64_t batch_windows = 64);

// phases JSON of a DeepPhase run: {"format": "deepphase-phases", "fps",
// "frames", "channels", "shift"/"amplitude"/"frequency"/"offset" ([T][M]),
// "manifold" ([T][2M])}.
nlohmann::json deepphase_frames_to_json(const TrainedDeepPhase& trained, const DeepPhaseFrames& frames);

}  // namespace funphase::train
