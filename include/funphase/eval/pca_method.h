// The linear floor of Table 1: a PCA autoencoder of motion windows with as
// many numbers per window as a neural code (FunPhase-32C's 4 x 32 = 128 is
// judged beside PCA-128). It reads the windows exactly as the runs do (the
// run's frame rate, window length, stride, canonical frame; the model's own
// input: canonical 6D local rotations of every joint and the normalised
// root), is fitted on the windows of that run's training split only, and
// reconstructs whole clips through windows overlapping by half, blended as
// the neural methods' are (train::WindowBlend). docs/evaluation.md.
//
// Usage:
//   auto pca = make_pca_method(*funphase_run, clips, 128);   // fitted like that run
//   data::Clip back = pca->reconstruct(clips[i]);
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
#include "funphase/eval/methods.h"
#include "funphase/motion/skeleton.h"

namespace funphase::eval {

// Principal component analysis of rows x [N, D]: their mean and the
// directions of largest variance, float64 on the CPU.
struct Pca {
  torch::Tensor mean;      // [D]
  torch::Tensor basis;     // [K, D] orthonormal rows, by decreasing variance
  torch::Tensor variance;  // [K] variance of the rows along each direction
  double total_variance = 0;  // summed over all D coordinates
  int64_t samples = 0;     // N

  int64_t components() const { return basis.defined() ? basis.size(0) : 0; }
  // The code of rows x [..., D]: (x - mean) V_k^T, [..., k], with the first
  // k directions (k < 0 or k > components(): all of them).
  torch::Tensor encode(const torch::Tensor& x, int64_t k = -1) const;
  // Rows back from codes [..., k]: mean + code V_k.
  torch::Tensor decode(const torch::Tensor& code) const;
  // decode(encode(x, k)) = mean + (x - mean) V_k^T V_k.
  torch::Tensor reconstruct(const torch::Tensor& x, int64_t k = -1) const;
  // Share of total_variance the first k directions hold (NaN when it is 0).
  double explained_variance(int64_t k = -1) const;
};

// Fits at most `max_components` (>= 0) directions to `rows` [N >= 1, D]:
// eigen-decomposition (float64) of the smaller of the Gram matrix
// Xc Xc^T [N, N] and the scatter matrix Xc^T Xc [D, D] of the centred rows
// Xc. Directions whose variance is below 1e-12 of the largest are left out,
// so K can be less than asked (at most the rank of Xc). Throws
// funphase::Error for a bad shape or count.
Pca fit_pca(const torch::Tensor& rows, int64_t max_components);

// The features of one window, as the PCA sees it: the model's input,
// rot6d [T, J, 6] flattened, then (root_cm [T, 3] - stats.root_mean) /
// stats.root_std flattened: [T * (6J + 3)] float64.
torch::Tensor pca_window_features(const torch::Tensor& rot6d, const torch::Tensor& root_cm,
                                  const data::NormalizationStats& stats);

struct PcaOptions {
  // Training windows the directions are fitted on, spread evenly over all of
  // them (0: all). The Gram matrix is at most this square.
  int64_t max_fit_windows = 2048;
};

struct PcaFit;  // one fit, shared by PCA methods of several sizes (pca_method.cpp)

class PcaMethod : public Method {
 public:
  PcaMethod(std::shared_ptr<const PcaFit> fit, int64_t components);

  std::string name() const override { return "PCA"; }
  // The number of components asked for (the code size it is compared at).
  int64_t channels() const override { return components_; }
  int64_t code_numbers() const override { return components_; }
  // "PCA-128".
  std::string label() const override;
  // Empty: a PCA is no run (its rows in results.json have no "run").
  const std::filesystem::path& run_dir() const override;
  // The split each clip had in the run it was fitted like (by clip name,
  // as given to make_pca_method), else as that run's dataset options split them.
  std::vector<data::Split> split_of(const std::vector<data::Clip>& clips) const override;
  // The options of the run it was fitted like (so model_fps() is that
  // run's dataset rate, 0 when it kept each clip's own).
  const data::DatasetOptions& dataset_options() const override;
  // Resampled to the run's rate, cut into windows overlapping by half (the
  // last ending at the last frame; a clip shorter than a window is padded
  // with its last frame), each canonicalised, projected on the components,
  // decoded (6D re-orthonormalised, root de-normalised, back to world
  // space), blended, and resampled back to `clip`'s rate. Throws
  // funphase::Error naming the clip when no training window had its
  // skeleton's topology.
  data::Clip reconstruct(const data::Clip& clip) override;
  // {"method", "label", "components", "code_numbers", "fitted_like" (run
  // folder), "fitted_like_label", "fps", "window_frames", "stride",
  // "train_clips", "topologies": [{"joints", "feature_numbers",
  // "train_windows", "fit_windows", "components", "explained_variance"}]}.
  nlohmann::json describe() const override;

  int64_t components() const { return components_; }
  // Normalisation of the training windows (the root's mean and deviation).
  const data::NormalizationStats& stats() const;
  // The PCA fitted for `skeleton`'s topology; throws funphase::Error naming
  // `source` when there is none.
  const Pca& pca_of(const motion::Skeleton& skeleton, const std::string& source) const;
  // Features [..., D] (pca_window_features) through this method's components.
  torch::Tensor reconstruct_features(const torch::Tensor& features, const motion::Skeleton& skeleton) const;

 private:
  std::shared_ptr<const PcaFit> fit_;
  int64_t components_;
};

// A PCA with `components` (>= 1) numbers per window, fitted on the windows of
// the clips that `like.split_of(clips)` puts in the training split, cut with
// `like.dataset_options()` (frame rate, window length, stride; `clips` are
// already cut in time as eval::runs_cut says). Throws funphase::Error when
// that split has no window.
std::unique_ptr<PcaMethod> make_pca_method(const Method& like, const std::vector<data::Clip>& clips,
                                           int64_t components, const PcaOptions& options = {});
// One PCA per entry of `components`, in that order, from one fit.
std::vector<std::unique_ptr<PcaMethod>> make_pca_methods(const Method& like, const std::vector<data::Clip>& clips,
                                                         const std::vector<int64_t>& components,
                                                         const PcaOptions& options = {});

// The PCA rows `funphase eval` adds. Without `sizes`: one per distinct
// code_numbers() among `methods`, in order of first appearance, each fitted
// like the first method with that code size. With `sizes`: one per distinct
// size, fitted like methods.front(). Methods that cut the same training
// windows (frame rate, window, stride and split) share one fit.
std::vector<std::unique_ptr<PcaMethod>> make_pca_floor(const std::vector<Method*>& methods,
                                                       const std::vector<data::Clip>& clips,
                                                       const std::vector<int64_t>& sizes = {},
                                                       const PcaOptions& options = {});

}  // namespace funphase::eval
