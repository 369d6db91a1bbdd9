// Training, saving and using the style classifier (style_classifier.h) on a
// labelled motion folder.
//
// A classifier folder (CRUN):
//   CRUN/classifier.json  config, classes, skeleton, frame rate, split, seed,
//                         held-out accuracy (written last: its presence marks
//                         a complete folder)
//   CRUN/classifier.pt    weights and input statistics (and the epoch count)
//   CRUN/log.jsonl        one line per epoch: loss, train and held-out accuracy
//
// Usage:
//   auto clips = data::load_clips_cached("/data/bandai_namco", {}).clips;
//   auto result = eval::train_style_classifier(clips, {}, "crun");
//   auto trained = eval::load_style_classifier("crun", torch::kCPU);
//   torch::Tensor windows = eval::clip_style_windows(trained, clip);  // [N, 60, J, 3]
//   torch::Tensor feats = eval::style_features(trained, windows);      // [N, 512]
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include <torch/types.h>

#include "funphase/data/clip.h"
#include "funphase/eval/style_classifier.h"
#include "funphase/train/step_driver.h"

namespace funphase::eval {

struct StyleTrainOptions {
  std::string label_kind = "style";  // clip label that names the class
  double fps = 30.0;                 // clips are resampled to this rate (> 0)
  int64_t window_frames = 60;        // T of a window (CAMDM: 60 at 30 fps)
  int64_t stride = 10;               // frames between window starts
  double heldout_fraction = 0.2;     // share of clips held out (by clip), in (0, 1)
  uint64_t split_seed = 0;           // decides the held-out clips
  uint64_t seed = 0;                 // initialisation and batch order
  int64_t epochs = 50;               // CAMDM: 50
  int64_t batch_size = 256;          // >= 2 (batch norm)
  double lr = 1e-3;                  // Adam (CAMDM: 1e-3)
  std::string data_path;             // recorded in classifier.json only
  // Where the training's progress bar, notes and warnings go
  // (train/step_driver.h): empty callbacks draw on stderr; quiet = true
  // shows only warnings.
  train::Reporting reporting;
};
// Throws funphase::Error naming the first bad field.
void validate_style_train_options(const StyleTrainOptions& options);

// A classifier ready to use (eval mode).
struct TrainedStyleClassifier {
  std::filesystem::path dir;
  StyleTrainOptions options;
  StyleClassifierConfig config;
  std::vector<std::string> classes;       // class index -> label value, sorted
  std::vector<std::string> joint_names;   // the skeleton it reads (topology)
  std::vector<int64_t> parents;
  double heldout_accuracy = 0.0;          // window-level, in [0, 1]
  double heldout_clip_accuracy = 0.0;     // clip-level (mean logits over a clip's windows)
  int64_t heldout_windows = 0, heldout_clips = 0, train_windows = 0, train_clips = 0;
  int64_t epochs_done = 0;
  StyleClassifier model{nullptr};
  torch::Device device{torch::kCPU};

  // Class index of `label`, -1 when unknown.
  int64_t class_index(const std::string& label) const;
};

struct StyleTrainResult {
  TrainedStyleClassifier classifier;
  double final_loss = 0.0;
  double train_accuracy = 0.0;
  double seconds = 0.0;
};

// Trains on the clips that carry options.label_kind (the rest are ignored),
// split by clip with options.split_seed, and writes the folder `out`
// (atomically per file). All labelled clips must share one topology (joint
// names and parents; offsets may differ). Throws funphase::Error for bad
// options, no labelled clips, fewer than 2 classes, mixed topologies, or no
// training window (clips shorter than the window).
StyleTrainResult train_style_classifier(const std::vector<data::Clip>& clips, const StyleTrainOptions& options,
                                        const std::filesystem::path& out);

// Role of every clip in a classifier's training, by clip index: -1 carries
// no options.label_kind label (ignored), 0 trains, 1 is held out. The split
// of the labelled clips in their order (data::split_clips with
// test_fraction = heldout_fraction, seed = split_seed), so the same clips
// and options give the same split that train_style_classifier used.
std::vector<int> style_clip_roles(const std::vector<data::Clip>& clips, const StyleTrainOptions& options);

// Reads a classifier folder; throws funphase::Error naming the folder and
// what is missing or malformed.
TrainedStyleClassifier load_style_classifier(const std::filesystem::path& dir, torch::Device device);

// Style windows [N, T, J, 3] of a clip as the classifier reads it: resampled
// to the classifier's rate, forward kinematics, style_frames, windows every
// `stride` frames (0: the classifier's own stride). Throws funphase::Error
// naming the clip when its skeleton's topology is not the classifier's.
// N = 0 for a clip shorter than a window.
torch::Tensor clip_style_windows(const TrainedStyleClassifier& classifier, const data::Clip& clip,
                                 int64_t stride = 0);

// Features [N, feature_dim] and logits [N, classes] of windows [N, T, J, 3],
// in batches, no gradients, float32 on the CPU.
torch::Tensor style_features(const TrainedStyleClassifier& classifier, const torch::Tensor& windows);
torch::Tensor style_logits(const TrainedStyleClassifier& classifier, const torch::Tensor& windows);

}  // namespace funphase::eval
