// A reconstruction method as the evaluation sees it: a name, a channel
// count, the run it came from, and "whole clip in, whole clip out". Each kind
// of trained run (FunPhase, Function AE, DeepPhase) is one adapter, so the
// evaluation loop knows nothing about any model.
#pragma once

#include <cstdint>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include <nlohmann/json_fwd.hpp>
#include <torch/types.h>

#include "funphase/data/clip.h"
#include "funphase/data/dataset.h"

namespace funphase::train {
struct TrainedModel;
}

namespace funphase::eval {

class Method {
 public:
  virtual ~Method() = default;
  // "FunPhase", "Function AE", "DeepPhase" ("PCA" for the linear floor, pca_method.h).
  virtual std::string name() const = 0;
  // Latent channels C (the paper's "-32C").
  virtual int64_t channels() const = 0;
  // How many numbers the method's code holds per window: FunPhase 4C (s, a,
  // f, b per channel), Function AE C x latent_length, DeepPhase 4C; the size
  // a PCA of the same windows is compared at (eval/pca_method.h).
  virtual int64_t code_numbers() const = 0;
  // The row label of Table 1; by default name + "-" + channels + "C".
  virtual std::string label() const;
  virtual const std::filesystem::path& run_dir() const = 0;
  // The split `clips` had in this method's training run (same order as
  // `clips`), reproduced from the run's dataset options and seed.
  // `clips` are as split_clips_in_time(loaded clips, dataset_options()) gave them.
  virtual std::vector<data::Split> split_of(const std::vector<data::Clip>& clips) const = 0;
  // The dataset options (split, frame rate, window) the run was trained with.
  virtual const data::DatasetOptions& dataset_options() const = 0;
  // The frame rate the method works at (its run's training rate), or 0 when
  // it works at each clip's own rate (a run trained with the clips' native
  // rates). By default dataset_options().fps; DeepPhase: its model's rate.
  // Table 1 is scored at this rate (eval::runs_fps).
  virtual double model_fps() const { return dataset_options().fps; }
  // Whether reconstruct() decodes at the clip's own rate itself (a decoder
  // of continuous time: FunPhase, Function AE) rather than reconstructing at
  // model_fps() and resampling (DeepPhase, PCA). The super-resolution table
  // says which rows got there how.
  virtual bool decodes_any_rate() const { return false; }
  // Reconstructs a whole clip of any length through the method's
  // overlapping windows; returns it at `clip`'s frame rate on `clip`'s
  // skeleton (a frame or so shorter when the model rate does not divide the
  // clip's): decoded at that rate when decodes_any_rate(), else
  // reconstructed at model_fps() and resampled. Throws funphase::Error
  // naming the clip when the skeleton is not the run's.
  virtual data::Clip reconstruct(const data::Clip& clip) = 0;
  // The FunPhase model of the run, for keyframe in-betweening (Table 7);
  // nullptr for methods that have none (DeepPhase).
  virtual train::TrainedModel* funphase_model() { return nullptr; }
  // What results.json records about the run: dir, kind, channels, steps,
  // seed, frame rate, window, data path and format it was trained on.
  virtual nlohmann::json describe() const = 0;
};

// Loads the run in `dir`: a DeepPhase run (train/deepphase_run.h) when its
// config.json names kind "deepphase", else a FunPhase or Function AE run
// (train/run.h). Throws funphase::Error "DIR: not a run folder ..." when
// `dir` holds no run, "DIR/config.json: a diffusion run, not an autoencoder
// run ..." when it holds another kind.
std::unique_ptr<Method> load_method(const std::filesystem::path& dir, torch::Device device);

// Adapter for FunPhase and Function AE runs (train::encode_clip /
// train::decode_clip, windows overlapping by half, raised-cosine blending).
std::unique_ptr<Method> make_funphase_method(train::TrainedModel trained);

}  // namespace funphase::eval
