#include "funphase/nn/phase_layer.h"

#include <cmath>

#include <torch/torch.h>

namespace funphase::nn {
namespace {
// Keeps sqrt and the frequency ratio differentiable for an all-constant
// channel; negligible against the power of any real signal (P ~ N² a²).
constexpr double kPowerEpsilon = 1e-12;
}  // namespace

PhaseLayerImpl::PhaseLayerImpl(int64_t channels, int64_t latent_length)
    : channels_(channels), latent_length_(latent_length) {
  TORCH_CHECK(channels >= 1 && latent_length >= 4, "PhaseLayer: channels >= 1 and latent_length >= 4 needed");
  // Xavier-uniform per channel's Linear(N -> 2), zero bias.
  const double bound = std::sqrt(6.0 / static_cast<double>(latent_length + 2));
  shift_weight = register_parameter("shift_weight", torch::empty({channels, 2, latent_length}).uniform_(-bound, bound));
  shift_bias = register_parameter("shift_bias", torch::zeros({channels, 2}));
}

torch::Tensor PhaseLayerImpl::grid(int64_t latent_length, const torch::TensorOptions& options) {
  return torch::arange(latent_length, options.requires_grad(false)) * (2.0 * M_PI / static_cast<double>(latent_length));
}

double PhaseLayerImpl::max_frequency() const { return 0.5 * static_cast<double>(latent_length_) / (2.0 * M_PI); }

PhaseParams PhaseLayerImpl::forward(const torch::Tensor& latent) {
  TORCH_CHECK(latent.dim() == 3 && latent.size(1) == channels_ && latent.size(2) == latent_length_,
              "PhaseLayer: latent [B,", channels_, ",", latent_length_, "] expected, got ", latent.sizes());
  const double n = static_cast<double>(latent_length_);
  torch::Tensor spectrum = torch::fft::rfft(latent, c10::nullopt, -1);  // [B,C,N/2+1] complex
  // |X_k|² as re² + im²: abs() has an undefined gradient at X_k = 0.
  torch::Tensor power = torch::view_as_real(spectrum.slice(-1, 1)).pow(2).sum(-1);  // k >= 1
  torch::Tensor bins = torch::arange(1, spectrum.size(-1), latent.options()) * (1.0 / (2.0 * M_PI));
  torch::Tensor total = power.sum(-1) + kPowerEpsilon;
  PhaseParams params;
  params.frequency = (power * bins).sum(-1) / total;
  params.amplitude = 2.0 * total.sqrt() / n;
  params.offset = torch::real(spectrum.select(-1, 0)) / n;
  // v[b,c,i] = Σ_n W[c,i,n] latent[b,c,n] + bias[c,i]
  torch::Tensor v = torch::einsum("bcn,cin->bci", {latent, shift_weight}) + shift_bias;
  torch::Tensor turns = torch::atan2(v.select(-1, 1), v.select(-1, 0)) * (1.0 / (2.0 * M_PI));
  // atan2 can return +π exactly; fold it to −0.5 so s lies in [−0.5, 0.5).
  params.shift = torch::where(turns >= 0.5, turns - 1.0, turns);
  return params;
}

torch::Tensor PhaseLayerImpl::rebuild(const PhaseParams& params, int64_t latent_length) {
  TORCH_CHECK(params.frequency.defined() && params.shift.defined() && params.amplitude.defined() &&
                  params.offset.defined(),
              "PhaseLayer::rebuild: all four parameters are needed");
  torch::Tensor tau = grid(latent_length, params.frequency.options());  // [N]
  torch::Tensor f = params.frequency.unsqueeze(-1), s = params.shift.unsqueeze(-1);
  torch::Tensor a = params.amplitude.unsqueeze(-1), b = params.offset.unsqueeze(-1);
  return a * torch::sin(2.0 * M_PI * (f * tau - s)) + b;
}

torch::Tensor PhaseLayerImpl::manifold(const PhaseParams& params) {
  torch::Tensor angle = 2.0 * M_PI * params.shift;
  torch::Tensor pair = torch::stack({params.amplitude * angle.sin(), params.amplitude * angle.cos()}, -1);
  return pair.flatten(-2);
}

}  // namespace funphase::nn
