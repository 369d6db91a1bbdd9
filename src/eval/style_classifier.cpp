#include "funphase/eval/style_classifier.h"

#include <cmath>
#include <string>

#include <torch/torch.h>

#include "funphase/core/error.h"

namespace funphase::eval {

void validate_style_classifier_config(const StyleClassifierConfig& c) {
  auto bad = [](const std::string& field, const std::string& why) {
    throw Error("style classifier config: " + field + " " + why);
  };
  if (c.joints < 1) bad("joints", "must be at least 1, got " + std::to_string(c.joints));
  if (c.window_frames < 3) bad("window_frames", "must be at least 3, got " + std::to_string(c.window_frames));
  if (c.classes < 2) bad("classes", "must be at least 2, got " + std::to_string(c.classes));
  if (c.conv1_channels < 1 || c.conv2_channels < 1 || c.hidden < 1 || c.feature_dim < 1)
    bad("widths", "must all be at least 1");
  if (!(c.dropout >= 0.0 && c.dropout < 1.0)) bad("dropout", "must be in [0, 1)");
  if (!std::isfinite(c.leaky_slope)) bad("leaky_slope", "must be finite");
}

StyleConvBlockImpl::StyleConvBlockImpl(int64_t in_channels, int64_t out_channels, double leaky_slope)
    : slope_(leaky_slope) {
  conv_ = register_module("conv", torch::nn::Conv1d(torch::nn::Conv1dOptions(in_channels, out_channels, 3).padding(1)));
  bn_ = register_module("bn", torch::nn::BatchNorm1d(out_channels));
  skip_ = register_module("skip", torch::nn::Conv1d(torch::nn::Conv1dOptions(in_channels, out_channels, 1)));
}

torch::Tensor StyleConvBlockImpl::forward(const torch::Tensor& x) {
  return torch::leaky_relu(bn_->forward(conv_->forward(x)), slope_) + skip_->forward(x);
}

StyleClassifierImpl::StyleClassifierImpl(const StyleClassifierConfig& config) : config_(config) {
  validate_style_classifier_config(config_);
  const int64_t in = 3 * config_.joints;
  block1_ = register_module("block1", StyleConvBlock(in, config_.conv1_channels, config_.leaky_slope));
  block2_ = register_module("block2", StyleConvBlock(config_.conv1_channels, config_.conv2_channels, config_.leaky_slope));
  dropout_ = register_module("dropout", torch::nn::Dropout(config_.dropout));
  fc1_ = register_module("fc1", torch::nn::Linear(config_.conv2_channels * config_.window_frames, config_.hidden));
  bn1_ = register_module("bn1", torch::nn::BatchNorm1d(config_.hidden));
  fc2_ = register_module("fc2", torch::nn::Linear(config_.hidden, config_.feature_dim));
  bn2_ = register_module("bn2", torch::nn::BatchNorm1d(config_.feature_dim));
  out_ = register_module("out", torch::nn::Linear(config_.feature_dim, config_.classes));
  input_mean_ = register_buffer("input_mean", torch::zeros({in}));
  input_std_ = register_buffer("input_std", torch::ones({in}));
}

torch::Tensor StyleClassifierImpl::features(const torch::Tensor& frames) {
  TORCH_CHECK(frames.dim() == 4 && frames.size(1) == config_.window_frames && frames.size(2) == config_.joints &&
                  frames.size(3) == 3,
              "style classifier: expected frames [B, ", config_.window_frames, ", ", config_.joints, ", 3], got ",
              frames.sizes());
  const int64_t b = frames.size(0), t = config_.window_frames;
  torch::Tensor x = frames.to(input_mean_.device(), torch::kFloat32).reshape({b, t, 3 * config_.joints});
  x = ((x - input_mean_) / input_std_).transpose(1, 2);  // [B, 3J, T]
  x = block2_->forward(block1_->forward(x));
  x = dropout_->forward(x).flatten(1);
  x = torch::leaky_relu(bn1_->forward(fc1_->forward(x)), config_.leaky_slope);
  return torch::leaky_relu(bn2_->forward(fc2_->forward(x)), config_.leaky_slope);
}

torch::Tensor StyleClassifierImpl::classify_features(const torch::Tensor& features) {
  return out_->forward(features);
}

torch::Tensor StyleClassifierImpl::forward(const torch::Tensor& frames) {
  return classify_features(features(frames));
}

void StyleClassifierImpl::set_input_statistics(const torch::Tensor& frames) {
  TORCH_CHECK(frames.size(-1) == 3 && frames.size(-2) == config_.joints, "style classifier statistics: expected [..., ",
              config_.joints, ", 3], got ", frames.sizes());
  torch::NoGradGuard no_grad;
  torch::Tensor flat = frames.to(torch::kFloat64).reshape({-1, 3 * config_.joints});
  torch::Tensor mean = flat.mean(0);
  torch::Tensor std = flat.size(0) > 1 ? flat.std(0) : torch::ones_like(mean);
  input_mean_.copy_(mean.to(torch::kFloat32));
  input_std_.copy_(std.clamp_min(1e-3).to(torch::kFloat32));
}

torch::Tensor style_frames(const torch::Tensor& positions, const torch::Tensor& root_rotations,
                           const data::FacingJoints& facing) {
  TORCH_CHECK(positions.dim() == 3 && positions.size(2) == 3, "style_frames: positions must be [T, J, 3], got ",
              positions.sizes());
  TORCH_CHECK(root_rotations.dim() == 2 && root_rotations.size(0) == positions.size(0) && root_rotations.size(1) == 4,
              "style_frames: root rotations must be [T, 4], got ", root_rotations.sizes());
  torch::Tensor p = positions.to(torch::kFloat64);
  torch::Tensor yaw = data::facing_yaw(data::facing_directions(p, root_rotations.to(torch::kFloat64), facing));  // [T]
  torch::Tensor root = p.select(1, 0);  // [T, 3]
  torch::Tensor x = p.select(2, 0) - root.select(1, 0).unsqueeze(1);  // [T, J]
  torch::Tensor z = p.select(2, 2) - root.select(1, 2).unsqueeze(1);
  torch::Tensor c = torch::cos(yaw).unsqueeze(1), s = torch::sin(yaw).unsqueeze(1);
  // R_y(-yaw): x' = x cos - z sin, z' = x sin + z cos (facing (sin, 0, cos) -> +Z).
  return torch::stack({x * c - z * s, p.select(2, 1), x * s + z * c}, 2).to(torch::kFloat32);
}

torch::Tensor style_windows(const torch::Tensor& frames, int64_t window, int64_t stride) {
  TORCH_CHECK(window >= 1 && stride >= 1, "style_windows: window and stride must be positive");
  TORCH_CHECK(frames.dim() == 3, "style_windows: frames must be [T, J, 3], got ", frames.sizes());
  if (frames.size(0) < window) return torch::empty({0, window, frames.size(1), frames.size(2)}, frames.options());
  // unfold gives [N, J, 3, window]; move time back to dim 1.
  return frames.unfold(0, window, stride).permute({0, 3, 1, 2}).contiguous();
}

}  // namespace funphase::eval
