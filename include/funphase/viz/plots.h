// PNG plots drawn by gnuplot (Debian's gnuplot-nox, pngcairo terminal) from
// C++: the paper's Figure 3 (principal components of the phase manifold next
// to those of the raw motion features), per-channel phase parameters over
// time, and training curves. Data goes to a temporary folder, gnuplot writes
// a temporary PNG beside the target, which is then renamed over it, so a
// failed plot never leaves a half-written file.
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include <torch/types.h>

#include "funphase/data/clip.h"

namespace funphase::viz {

// Principal components of the rows of `x` [T, D] (T samples): the
// eigenvectors of the sample covariance (divided by T-1), by decreasing
// variance. With `standardize` each column is first divided by its standard
// deviation (constant columns are left at zero), i.e. PCA of the correlation
// matrix, so features in different units (cm, radians) weigh alike.
struct Pca {
  torch::Tensor mean;        // [D] float64
  torch::Tensor scale;       // [D] float64, 1 where not standardised
  torch::Tensor components;  // [k, D] float64, orthonormal rows, sign fixed so the largest |entry| is positive
  torch::Tensor variance;    // [k] float64, variance along each component
  torch::Tensor explained;   // [k] float64, share of the total variance, in [0, 1]
  torch::Tensor projected;   // [T, k] float64, the centred (scaled) rows on the components
};
// k <= min(T, D); throws funphase::Error for T < 2 or non-finite input.
Pca pca(const torch::Tensor& x, int64_t k, bool standardize);

// The paper's "original motion features (root position and joint angles)"
// per frame: [T, 3 + 6J] float32 = root position (cm) then every joint's
// local rotation in 6D (motion/rotation.h).
torch::Tensor raw_motion_features(const data::Clip& clip);

struct PlotSize {
  int width = 1600, height = 1000;  // pixels
};
// "1280x720" -> {1280, 720}; throws funphase::Error naming `option` unless
// both are integers in 32..10000.
PlotSize parse_size(const std::string& text, const std::string& option);

// Figure 3: a 2x2 PNG, top row the phase manifold's PCs (PC1-PC2 and a 3D
// view of PC1-PC3), bottom row the raw features' PCs, points joined in time
// order and coloured by time (seconds). `manifold` [T, 2C] and `raw` [T, D]
// are per frame at `fps`.
void plot_manifold_pca(const torch::Tensor& manifold, const torch::Tensor& raw, double fps, const std::string& title,
                       const std::filesystem::path& png, const PlotSize& size = {});

// Several motions in one phase space (WalkTheDog's shared manifold across
// species): one PCA fitted on every row of `manifolds` (each [T_i, 2C], one
// clip each, the same C), each clip's PC1-PC2 and PC1-PC2-PC3 path drawn in
// its own colour with its `labels` entry as key. Returns the PCA (rows in
// clip order). Throws funphase::Error for fewer than two clips or channel
// counts that differ.
Pca plot_shared_manifold(const std::vector<torch::Tensor>& manifolds, const std::vector<std::string>& labels,
                         const std::string& title, const std::filesystem::path& png, const PlotSize& size = {});

// Four stacked panels over time (s): phase shift (cycles), amplitude,
// frequency, offset, one line per channel. Each tensor is [T, C] at `fps`.
void plot_phase_parameters(const torch::Tensor& shift, const torch::Tensor& amplitude, const torch::Tensor& frequency,
                           const torch::Tensor& offset, double fps, const std::string& title,
                           const std::filesystem::path& png, const PlotSize& size = {});

// One logged training step (train/trainer.cpp's log.jsonl lines); NaN where
// the line has no such value.
struct TrainingLogRow {
  int64_t step = 0;
  double loss, val_loss, lr;
};
// Reads RUN/log.jsonl; throws funphase::InputError naming the file and line
// for a malformed line or a log without steps.
std::vector<TrainingLogRow> read_training_log(const std::filesystem::path& log_jsonl);

// Training loss and validation loss (log scale) over steps, learning rate on
// its own panel below.
void plot_training_curves(const std::vector<TrainingLogRow>& rows, const std::string& title,
                          const std::filesystem::path& png, const PlotSize& size = {});

}  // namespace funphase::viz
