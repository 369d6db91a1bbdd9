// The periodic bottleneck (DeepPhase's FFT layer, paper §3.1 Eq. 1, §4.1).
//
// Conventions (also in docs/model.md):
// - The latent axis of length N = latent_length is treated as one window of
//   length 2π: grid τ_n = 2π n / N, n = 0..N-1 (periodic, matching the
//   circular bottleneck convolution).
// - Frequencies are in cycles per unit τ: FFT bin k has f_k = k / (2π), so
//   f ∈ [0, f_max] with f_max = 0.5 N / (2π), as in the paper's Eq. 9.
// - Rebuilt channel: a·sin(2π(f·τ − s)) + b (the paper's −s; DeepPhase's
//   code uses +s).
// - shift s ∈ [−0.5, 0.5) cycles, amplitude a ≥ 0, offset b any real.
//
// From a latent [B,C,N]: X = rfft over the latent axis; P_k = |X_k|², k ≥ 1;
// f = Σ f_k P_k / Σ P_k; a = 2 sqrt(Σ P_k) / N; b = Re(X_0) / N; s from a
// per-channel learned Linear(N→2) (v0, v1): s = atan2(v1, v0) / 2π.
// For a channel that is exactly A·sin(kτ − θ) + B with integer 1 ≤ k < N/2
// this gives f = k/2π, a = A, b = B exactly (up to rounding). For a
// non-integer number of cycles the power leaks into neighbouring bins: f is
// the power-weighted mean bin (close to, not equal to, the true frequency)
// and a is the RMS-equivalent amplitude of the periodic extension, which the
// window's discontinuity makes differ from A by a few percent.
#pragma once

#include <cstdint>

#include <torch/nn/module.h>

namespace funphase::nn {

struct PhaseParams {
  torch::Tensor shift, amplitude, frequency, offset;  // each [B,C]
};

class PhaseLayerImpl : public torch::nn::Module {
 public:
  PhaseLayerImpl(int64_t channels, int64_t latent_length);

  // latent [B,C,N] -> parameters, each [B,C]. Differentiable.
  PhaseParams forward(const torch::Tensor& latent);
  // parameters -> [B,C,N] sinusoids on the τ grid (dtype/device of the params).
  torch::Tensor rebuild(const PhaseParams& params) const { return rebuild(params, latent_length_); }
  static torch::Tensor rebuild(const PhaseParams& params, int64_t latent_length);
  // τ grid [N]: 2π n / N, n = 0..N-1.
  static torch::Tensor grid(int64_t latent_length, const torch::TensorOptions& options);
  // (a·sin 2πs, a·cos 2πs) per channel, interleaved: [B,2C] (paper Eqs. 2–3).
  static torch::Tensor manifold(const PhaseParams& params);
  // f_max = 0.5 N / (2π).
  double max_frequency() const;

  int64_t channels() const { return channels_; }
  int64_t latent_length() const { return latent_length_; }

  // Phase regressor: per channel, v[c] = weight[c] · latent[c] + bias[c].
  torch::Tensor shift_weight;  // [C,2,N]
  torch::Tensor shift_bias;    // [C,2]

 private:
  int64_t channels_, latent_length_;
};
TORCH_MODULE(PhaseLayer);

}  // namespace funphase::nn
