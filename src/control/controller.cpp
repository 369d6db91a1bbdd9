#include "funphase/control/controller.h"

#include <cmath>

#include <nlohmann/json.hpp>
#include <torch/torch.h>

#include "funphase/core/error.h"
#include "funphase/core/json_reader.h"

namespace funphase::control {
using nlohmann::json;

void ControllerNetConfig::validate(const std::string& source) const {
  auto need = [&](bool ok, const char* key, const char* problem) {
    if (!ok) throw Error(source + ": " + key + ": " + problem);
  };
  need(experts >= 1, "experts", "must be >= 1");
  need(hidden >= 1, "hidden", "must be >= 1");
  need(layers >= 1, "layers", "must be >= 1");
  need(gating_hidden >= 1, "gating_hidden", "must be >= 1");
  need(dropout >= 0 && dropout < 1, "dropout", "must be in [0, 1)");
  need(input_dim >= 1, "input_dim", "must be >= 1 (resolved from the data)");
  need(gating_dim >= 1, "gating_dim", "must be >= 1 (resolved from the data)");
  need(output_dim >= 1, "output_dim", "must be >= 1 (resolved from the data)");
}

void to_json(json& j, const ControllerNetConfig& c) {
  j = json{{"experts", c.experts},     {"hidden", c.hidden},         {"layers", c.layers},
           {"gating_hidden", c.gating_hidden}, {"dropout", c.dropout}, {"input_dim", c.input_dim},
           {"gating_dim", c.gating_dim}, {"output_dim", c.output_dim}};
}

void from_json(const json& j, ControllerNetConfig& c) {
  JsonObjectReader r(j, "net");
  r.optional("experts", c.experts);
  r.optional("hidden", c.hidden);
  r.optional("layers", c.layers);
  r.optional("gating_hidden", c.gating_hidden);
  r.optional("dropout", c.dropout);
  r.optional("input_dim", c.input_dim);
  r.optional("gating_dim", c.gating_dim);
  r.optional("output_dim", c.output_dim);
  r.finish();
}

MixtureLinearImpl::MixtureLinearImpl(int64_t experts, int64_t in, int64_t out) {
  // Every expert starts from its own draw of the Glorot-uniform range, as
  // MANN initialises its expert weights.
  const double bound = std::sqrt(6.0 / static_cast<double>(in + out));
  weight = register_parameter("weight", torch::empty({experts, out, in}).uniform_(-bound, bound));
  bias = register_parameter("bias", torch::zeros({experts, out}));
}

torch::Tensor MixtureLinearImpl::forward(const torch::Tensor& x, const torch::Tensor& blend) {
  const int64_t K = weight.size(0), out = weight.size(1), in = weight.size(2);
  TORCH_CHECK(x.dim() == 2 && x.size(1) == in, "MixtureLinear: input must be [B, ", in, "]");
  TORCH_CHECK(blend.dim() == 2 && blend.size(0) == x.size(0) && blend.size(1) == K,
              "MixtureLinear: blend must be [B, ", K, "]");
  const int64_t B = x.size(0);
  // The per-sample blended parameters, then one matrix-vector product each.
  auto w = torch::matmul(blend, weight.reshape({K, out * in})).view({B, out, in});
  auto b = torch::matmul(blend, bias);
  return torch::bmm(w, x.unsqueeze(2)).squeeze(2) + b;
}

ControllerNetImpl::ControllerNetImpl(ControllerNetConfig config) : config_(std::move(config)) {
  config_.validate("controller network");
  const auto& c = config_;
  gate0 = register_module("gate0", torch::nn::Linear(c.gating_dim, c.gating_hidden));
  gate1 = register_module("gate1", torch::nn::Linear(c.gating_hidden, c.gating_hidden));
  gate2 = register_module("gate2", torch::nn::Linear(c.gating_hidden, c.experts));
  for (int64_t l = 0; l < c.layers; ++l) {
    const int64_t in = l == 0 ? c.input_dim : c.hidden;
    const int64_t out = l + 1 == c.layers ? c.output_dim : c.hidden;
    layers.push_back(register_module("layer" + std::to_string(l), MixtureLinear(c.experts, in, out)));
  }
  input_mean = register_buffer("input_mean", torch::zeros({c.input_dim}));
  input_std = register_buffer("input_std", torch::ones({c.input_dim}));
  gating_mean = register_buffer("gating_mean", torch::zeros({c.gating_dim}));
  gating_std = register_buffer("gating_std", torch::ones({c.gating_dim}));
  output_mean = register_buffer("output_mean", torch::zeros({c.output_dim}));
  output_std = register_buffer("output_std", torch::ones({c.output_dim}));
}

torch::Tensor ControllerNetImpl::blend_weights(const torch::Tensor& gating_input) {
  const double p = is_training() ? config_.dropout : 0.0;
  auto h = torch::dropout(gating_input, p, is_training());
  h = torch::elu(gate0(h));
  h = torch::dropout(h, p, is_training());
  h = torch::elu(gate1(h));
  h = torch::dropout(h, p, is_training());
  return torch::softmax(gate2(h), 1);
}

torch::Tensor ControllerNetImpl::forward(const torch::Tensor& input, const torch::Tensor& gating_input) {
  auto blend = blend_weights(gating_input);
  const double p = is_training() ? config_.dropout : 0.0;
  auto h = input;
  for (size_t l = 0; l < layers.size(); ++l) {
    h = layers[l]->forward(torch::dropout(h, p, is_training()), blend);
    if (l + 1 < layers.size()) h = torch::elu(h);
  }
  return h;
}

torch::Tensor ControllerNetImpl::predict(const torch::Tensor& input, const torch::Tensor& gating_input) {
  torch::NoGradGuard no_grad;
  const bool was_training = is_training();
  eval();
  const bool single = input.dim() == 1;
  auto x = normalize_input(single ? input.unsqueeze(0) : input);
  auto g = normalize_gating(single ? gating_input.unsqueeze(0) : gating_input);
  auto y = denormalize_output(forward(x, g));
  if (was_training) train();
  return single ? y.squeeze(0) : y;
}

void ControllerNetImpl::set_statistics(const torch::Tensor& im, const torch::Tensor& is, const torch::Tensor& gm,
                                       const torch::Tensor& gs, const torch::Tensor& om, const torch::Tensor& os) {
  torch::NoGradGuard no_grad;
  input_mean.copy_(im);
  input_std.copy_(is.clamp_min(1e-3));
  gating_mean.copy_(gm);
  gating_std.copy_(gs.clamp_min(1e-3));
  output_mean.copy_(om);
  output_std.copy_(os.clamp_min(1e-3));
}

int64_t ControllerNetImpl::parameter_count() const {
  int64_t n = 0;
  for (const auto& p : parameters()) n += p.numel();
  return n;
}

}  // namespace funphase::control
