// The motion style classifier that judges generated motion (FID features and
// style accuracy, docs/generation-metrics.md). Its design follows CAMDM's
// evaluation classifier:
//
//   input  [B, T, J, 3] style frames (below), T = 60 frames at 30 fps (2 s)
//   conv   Conv1d(3J -> 64, k 3, pad 1) + BN + LeakyReLU, plus a 1x1 Conv1d residual
//   conv   Conv1d(64 -> 128, k 3, pad 1) + BN + LeakyReLU, plus a 1x1 Conv1d residual
//   dropout 0.5, flatten [B, 128 T]
//   FC 1024 + BN + LeakyReLU
//   FC 512 + BN + LeakyReLU           <- the feature of FID (features())
//   FC -> classes                     <- logits (forward())
//
// Style frames: global joint positions made root-relative on the ground
// plane and turned per frame so the character faces +Z in every frame:
//   q_j(t) = R_y(-yaw(t)) * (p_j(t) - (r_x(t), 0, r_z(t)))
// with r the root joint's position and yaw(t) the facing of frame t
// (data/canonical.h). The height above the ground (y) is kept, so crouched and
// upright styles stay apart; heading and position on the floor are removed,
// so a style is recognised wherever and whichever way it walks.
//
// The network standardises its input itself with per-channel (3J) mean and
// standard deviation of the training frames, stored as buffers, so a saved
// classifier needs nothing else to read new motion.
#pragma once

#include <cstdint>
#include <vector>

#include <torch/nn/module.h>
#include <torch/nn/modules/batchnorm.h>
#include <torch/nn/modules/conv.h>
#include <torch/nn/modules/dropout.h>
#include <torch/nn/modules/linear.h>
#include <torch/nn/pimpl.h>
#include <torch/types.h>

#include "funphase/data/canonical.h"

namespace funphase::eval {

struct StyleClassifierConfig {
  int64_t joints = 0;          // J >= 1
  int64_t window_frames = 60;  // T >= 3 (CAMDM: 60 frames at 30 fps)
  int64_t classes = 0;         // >= 2
  int64_t conv1_channels = 64;
  int64_t conv2_channels = 128;
  int64_t hidden = 1024;
  int64_t feature_dim = 512;
  double dropout = 0.5;
  double leaky_slope = 0.2;
};
// Throws funphase::Error naming the first bad field.
void validate_style_classifier_config(const StyleClassifierConfig& config);

// Conv1d(k 3, same length) + BN + LeakyReLU, plus a 1x1 convolution of the
// input added after the activation (CAMDM's residual block).
class StyleConvBlockImpl : public torch::nn::Module {
 public:
  StyleConvBlockImpl(int64_t in_channels, int64_t out_channels, double leaky_slope);
  torch::Tensor forward(const torch::Tensor& x);  // [B, in, T] -> [B, out, T]

 private:
  torch::nn::Conv1d conv_{nullptr}, skip_{nullptr};
  torch::nn::BatchNorm1d bn_{nullptr};
  double slope_;
};
TORCH_MODULE(StyleConvBlock);

class StyleClassifierImpl : public torch::nn::Module {
 public:
  explicit StyleClassifierImpl(const StyleClassifierConfig& config);

  // frames [B, T, J, 3] style frames in cm (float32, T and J as configured)
  // -> [B, feature_dim]. In eval() mode deterministic.
  torch::Tensor features(const torch::Tensor& frames);
  // -> logits [B, classes].
  torch::Tensor forward(const torch::Tensor& frames);
  // Logits from features() (the last layer alone).
  torch::Tensor classify_features(const torch::Tensor& features);

  // Sets the input standardisation from training frames [N, T, J, 3] (or
  // [N, J, 3]): per-channel mean and standard deviation, floored at 1e-3 cm.
  void set_input_statistics(const torch::Tensor& frames);

  const StyleClassifierConfig& config() const { return config_; }

 private:
  StyleClassifierConfig config_;
  StyleConvBlock block1_{nullptr}, block2_{nullptr};
  torch::nn::Dropout dropout_{nullptr};
  torch::nn::Linear fc1_{nullptr}, fc2_{nullptr}, out_{nullptr};
  torch::nn::BatchNorm1d bn1_{nullptr}, bn2_{nullptr};
  torch::Tensor input_mean_, input_std_;  // buffers [3J]
};
TORCH_MODULE(StyleClassifier);

// Style frames [T, J, 3] (float32, cm) from global positions [T, J, 3] and
// the root's local rotations [T, 4] (w, x, y, z; the facing fallback when the
// skeleton has no left/right hip or shoulder pair), as in the file comment.
torch::Tensor style_frames(const torch::Tensor& positions, const torch::Tensor& root_rotations,
                           const data::FacingJoints& facing);

// Windows [N, window, J, 3] of frames [T, J, 3] starting every `stride`
// frames (N = 0 when T < window; the tail past the last full window is
// dropped). A copy, not a view.
torch::Tensor style_windows(const torch::Tensor& frames, int64_t window, int64_t stride);

}  // namespace funphase::eval
