// Controller runs: training data from clips and per-frame phase vectors,
// training (progress, log, atomic checkpoints, exact resume) and loading.
//
// A controller run folder (CRUN), in the layout of train/run_folder.h (kind
// "controller"; its parent, use "encoder", the phase run):
//   config.json        {"kind": "controller", "format_version", "parent", "controller": ControllerConfig,
//                       "layout": FeatureLayout, "phase": "funphase"|"deepphase"|"none",
//                       "data_path", "data_format", "label_pattern", "fps", "styles", "skeleton"}
//   start_states.json  per style (or "" without styles), one training frame to start from:
//                      its pose, trajectory and phase vectors
//   log.jsonl          one line per logged step (loss, lr, step time; val_loss when validated)
//   checkpoint.pt      network (with its normalisation statistics) + AdamW + step
//   metrics.json       final train and validation loss, parameters, frames
#pragma once

#include <cstdint>
#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include <nlohmann/json_fwd.hpp>
#include <torch/types.h>

#include "funphase/control/controller.h"
#include "funphase/control/features.h"
#include "funphase/train/step_driver.h"
#include "funphase/data/clip.h"
#include "funphase/motion/skeleton.h"

namespace funphase::control {

struct ControllerTrainOptions {
  int64_t steps = 20000;
  int64_t batch_size = 32;
  double lr = 1e-4;           // AdamW peak, warm-up then cosine (train/schedule.h)
  double min_lr = 1e-6;
  int64_t warmup_steps = 200;
  double weight_decay = 1e-4;
  double grad_clip = 1.0;     // max global gradient norm; <= 0 disables
  int64_t val_every = 500;    // 0: only at the end
  int64_t val_frames = 4096;  // validation frames, spread evenly
  int64_t checkpoint_every = 500;
  int64_t log_every = 50;
  uint64_t seed = 0;

  // Throws funphase::Error "controller training options: <key> ..." naming
  // the value when these cannot train (steps or batch < 1, a rate <= 0,
  // min_lr above lr, a negative cadence or validation size).
  void validate() const;
};
void to_json(nlohmann::json& j, const ControllerTrainOptions& o);
void from_json(const nlohmann::json& j, ControllerTrainOptions& o);

struct ControllerConfig {
  std::string preset;
  ControllerNetConfig net;
  FeatureConfig features;
  ControllerTrainOptions train;
};
void to_json(nlohmann::json& j, const ControllerConfig& c);
void from_json(const nlohmann::json& j, ControllerConfig& c);
// "tiny", "small", "paper" (configs/controller_<name>.json) or a JSON file.
// Throws funphase::Error naming the preset or file.
ControllerConfig load_controller_preset(const std::string& name_or_path);

// Where the phase vectors come from.
enum class PhaseSource { FunPhase, DeepPhase, None };
const char* phase_source_name(PhaseSource source);           // "funphase", "deepphase", "none"
PhaseSource parse_phase_source(const std::string& name);     // throws funphase::Error listing the names

// One training clip: at the controller's frame rate, with its phase vectors
// [T, phase_dim] (undefined for PhaseSource::None) and split.
struct ControllerClip {
  data::Clip clip;
  torch::Tensor phase;
  bool validation = false;  // false: train
};

// What a run records about where it came from (config.json).
struct ControllerRunInfo {
  ControllerConfig config;
  FeatureLayout layout;
  PhaseSource phase = PhaseSource::None;
  std::string ae_run, data_path, data_format = "auto", label_pattern;
  std::string ae_fingerprint;  // train::run_fingerprint(ae_run) at creation ("" without one); checked on load
  double fps = 0;
  std::vector<std::string> styles;
  motion::Skeleton skeleton;
};

// A frame to start generating from (start_states.json).
struct StartState {
  std::string clip;
  int64_t frame = 0;
  torch::Tensor pose;        // [12J]
  torch::Tensor trajectory;  // [4·(P+1+F)]
  torch::Tensor phase;       // [phase_dim] (undefined without phase)
};

void save_controller_run_info(const std::filesystem::path& dir, const ControllerRunInfo& info);
// Throws funphase::InputError naming the file when missing, malformed or not
// a controller run.
ControllerRunInfo load_controller_run_info(const std::filesystem::path& dir);

struct ControllerTrainResult {
  int64_t first_step = 0, steps_done = 0, parameters = 0;
  int64_t train_frames = 0, val_frames = 0;
  double final_loss = 0;      // mean over the last 50 steps
  double val_loss = 0;        // NaN without validation frames
};

// Trains a controller on `clips` (all of info.skeleton's topology, at
// info.fps) into `dir`. Fills info.layout and info.config.net's sizes from
// the data; with `resume` continues the run's checkpoint at the next step,
// drawing exactly what the uninterrupted run would have drawn (the same
// rows and dropout masks). Progress, a line about the run and warnings go to
// `reporting` (stderr by default). Throws funphase::Error for clips of another
// topology, phase tracks whose length disagrees with their clip, or no
// training frames.
ControllerTrainResult train_controller(ControllerRunInfo info, const std::vector<ControllerClip>& clips,
                                       const std::filesystem::path& dir, bool resume,
                                       const train::Reporting& reporting = {});

// A trained controller for generation (eval mode, CPU).
struct TrainedController {
  std::filesystem::path dir;
  ControllerRunInfo info;
  ControllerNet net{nullptr};
  std::map<std::string, StartState> starts;  // by style ("" without styles)
  int64_t step = 0;
};
// Throws funphase::Error naming `dir` and what is missing.
TrainedController load_trained_controller(const std::filesystem::path& dir);

}  // namespace funphase::control
