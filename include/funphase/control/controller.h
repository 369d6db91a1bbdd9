// The neural motion controller's network (paper §5.3, following DeepPhase's
// set-up): a weight-blended mixture of experts as in MANN (Zhang et al.
// 2018) and Local Motion Phases (Starke et al. 2020). A small gating network
// reads the gating input (the phase-manifold vector of Eq. 2, or joint
// velocities for the no-phase ablation) and gives softmax blend weights over
// K experts; every layer of the motion network uses, per sample, the blend of
// the K experts' weight matrices and biases (parameters are blended, not
// outputs), followed by ELU. Dropout acts on each layer's input while
// training.
//
// The network works on normalised vectors; the normalisation statistics of
// its inputs, gating inputs and outputs are buffers of the module, so they are
// saved and restored with its checkpoint (train/checkpoint.h).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <nlohmann/json_fwd.hpp>
#include <torch/nn/module.h>
#include <torch/nn/modules/linear.h>
#include <torch/nn/pimpl.h>

namespace funphase::control {

struct ControllerNetConfig {
  int64_t experts = 8;         // K >= 1
  int64_t hidden = 512;        // units of every hidden motion layer
  int64_t layers = 3;          // blended layers of the motion network, >= 1 (the last one is linear)
  int64_t gating_hidden = 32;  // units of the gating network's two hidden layers
  double dropout = 0.3;        // on every layer's input while training, in [0, 1)
  // Vector sizes, resolved from the data (features.h) before training.
  int64_t input_dim = 0;
  int64_t gating_dim = 0;
  int64_t output_dim = 0;
  // Throws funphase::Error naming `source` and the first bad field.
  void validate(const std::string& source) const;
};
void to_json(nlohmann::json& j, const ControllerNetConfig& c);
void from_json(const nlohmann::json& j, ControllerNetConfig& c);

// One layer of K experts: weight [K, out, in], bias [K, out]. For blend
// weights w [B, K] the layer computes y_b = (Σ_k w_bk W_k) x_b + Σ_k w_bk b_k.
class MixtureLinearImpl : public torch::nn::Module {
 public:
  MixtureLinearImpl(int64_t experts, int64_t in, int64_t out);
  // x [B, in], blend [B, K] -> [B, out].
  torch::Tensor forward(const torch::Tensor& x, const torch::Tensor& blend);
  torch::Tensor weight, bias;
};
TORCH_MODULE(MixtureLinear);

class ControllerNetImpl : public torch::nn::Module {
 public:
  explicit ControllerNetImpl(ControllerNetConfig config);

  // Gating: normalised gating input [B, G] -> blend weights [B, K] (softmax:
  // every row is positive and sums to 1). Linear-ELU-Linear-ELU-Linear.
  torch::Tensor blend_weights(const torch::Tensor& gating_input);
  // Normalised input [B, I] and gating input [B, G] -> normalised output [B, O].
  torch::Tensor forward(const torch::Tensor& input, const torch::Tensor& gating_input);
  // The same on raw (unnormalised) vectors, through the stored statistics;
  // no gradient, eval behaviour regardless of the module's mode.
  torch::Tensor predict(const torch::Tensor& input, const torch::Tensor& gating_input);

  // Stores the statistics (each [dim] float32). Standard deviations are
  // floored at 1e-3 so constant features do not divide by zero.
  void set_statistics(const torch::Tensor& input_mean, const torch::Tensor& input_std,
                      const torch::Tensor& gating_mean, const torch::Tensor& gating_std,
                      const torch::Tensor& output_mean, const torch::Tensor& output_std);
  torch::Tensor normalize_input(const torch::Tensor& x) const { return (x - input_mean) / input_std; }
  torch::Tensor normalize_gating(const torch::Tensor& g) const { return (g - gating_mean) / gating_std; }
  torch::Tensor normalize_output(const torch::Tensor& y) const { return (y - output_mean) / output_std; }
  torch::Tensor denormalize_output(const torch::Tensor& y) const { return y * output_std + output_mean; }

  const ControllerNetConfig& config() const { return config_; }
  int64_t parameter_count() const;

  torch::nn::Linear gate0{nullptr}, gate1{nullptr}, gate2{nullptr};
  std::vector<MixtureLinear> layers;
  torch::Tensor input_mean, input_std, gating_mean, gating_std, output_mean, output_std;  // buffers

 private:
  ControllerNetConfig config_;
};
TORCH_MODULE(ControllerNet);

}  // namespace funphase::control
