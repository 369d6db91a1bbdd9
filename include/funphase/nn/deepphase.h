// DeepPhase's Periodic Autoencoder (PAE; Starke et al. 2022), the baseline of
// the paper's Table 1, built on the same window features FunPhase encodes.
//
//   x [B,F,N]  per-frame features, channel-major (F = 6J + 3: every joint's 6D
//              local rotation, then the normalised root position)
//   Conv1d(F -> H, kernel N, padding N//2 left, N-1-N//2 right) -> LayerNorm over time -> ELU
//   Conv1d(H -> M, kernel N) -> latent [B,M,N]
//   FFT layer (no weights) + per-channel Linear(N -> 2) shift -> (s, a, f, b) each [B,M]
//   signal = a·sin(2π(f·t − s)) + b on the window's centred frame times t   [B,M,N]
//   Conv1d(M -> H, kernel N) -> LayerNorm over time -> ELU -> Conv1d(H -> F, kernel N) -> [B,F,N]
//
// Conventions (docs/deepphase.md has the reasoning):
// - t_n = (n − (N−1)/2) / fps, n = 0..N−1: frame times centred on the window
//   (DeepPhase's linspace(−w/2, w/2, N) with w = (N−1)/fps).
// - FFT bin k has frequency f_k = k / window_seconds with window_seconds =
//   N / fps, i.e. true Hz of the sampled window, so a channel that is exactly
//   A·sin(2π k t / window_seconds − θ) + B (integer 1 <= k < N/2) gives
//   f = k / window_seconds, a = A, b = B. (DeepPhase's code divides by
//   w = (N−1)/fps instead, which overstates every frequency by N/(N−1).)
// - Power P_k = |X_k|² for k >= 1 (DC dropped); f = Σ f_k P_k / Σ P_k;
//   a = 2·sqrt(Σ P_k) / N; b = Re(X_0) / N. The FFT layer and the shift
//   regressor are the project's PhaseLayer (phase_layer.h) with its
//   frequency rescaled from cycles per 2π to Hz.
// - Rebuilt channel a·sin(2π(f·t − s)) + b: the paper's −s, as phase_layer.h
//   (DeepPhase's code uses +s). s ∈ [−0.5, 0.5) cycles is the phase at t = 0,
//   the window's centre.
// - The norm is a LayerNorm over the time axis (per sample and channel, with
//   a learned gain and bias per frame), the "LN_v2" revision of DeepPhase;
//   other revisions used BatchNorm (batch-dependent at inference) or none.
// - Conv weights keep LibTorch's default initialisation (as DeepPhase).
// - Padding (config.padding): zeros as DeepPhase's code, or circular (the
//   window read as one period).
#pragma once

#include <cstdint>
#include <string>
#include <utility>

#include <nlohmann/json_fwd.hpp>
#include <torch/nn/module.h>
#include <torch/nn/modules/conv.h>
#include <torch/nn/modules/normalization.h>
#include <torch/nn/pimpl.h>

#include "funphase/nn/phase_layer.h"

namespace funphase::nn {

struct DeepPhaseConfig {
  std::string preset;     // name it was loaded as ("deepphase_small", or the file stem)
  int64_t channels = 0;   // M phase channels (2M manifold values per frame)
  int64_t hidden = 0;     // H intermediate channels; 0 = the joint count J (DeepPhase's choice)
  // How every conv pads the window: "zeros" (DeepPhase's code) or
  // "circular". With zeros a constant channel comes out of a kernel-N conv
  // varying over the window (the taps that fall on padding differ per frame),
  // so the decoder can build a whole window from the offsets b alone and the
  // phases need not move (docs/deepphase.md, the phase known answers); with
  // circular padding a constant stays constant and only the sinusoids carry
  // time.
  std::string padding = "zeros";
  // Sizes taken from the training data; presets leave them 0 and the trainer
  // fills them in (the run's config.json has them resolved).
  int64_t joints = 0;     // J joints per frame (the dataset's largest skeleton)
  int64_t frames = 0;     // N frames per window: the conv kernel and the FFT length
  double fps = 0;         // frame rate of the window (Hz)

  int64_t input_features() const { return 6 * joints + 3; }
  int64_t hidden_channels() const { return hidden > 0 ? hidden : joints; }
  double window_seconds() const { return static_cast<double>(frames) / fps; }
  bool resolved() const { return joints > 0 && frames > 0 && fps > 0; }

  // Throws funphase::InputError naming `source` and the key. With
  // `need_resolved`, joints / frames / fps must be set (frames >= 4).
  void validate(const std::string& source, bool need_resolved) const;
};

void to_json(nlohmann::json& json, const DeepPhaseConfig& config);
// channels is required; the others are optional; unknown keys are rejected.
// Throws funphase::Error "<key>: <problem>".
void from_json(const nlohmann::json& json, DeepPhaseConfig& config);

// Loads configs/<name>.json like nn::load_preset (same folders searched); a
// bare name is looked up as "deepphase_<name>" first, so `tiny` and `small`
// pick the DeepPhase presets matching the FunPhase ones. Throws
// funphase::Error naming the file and key.
DeepPhaseConfig load_deepphase_preset(const std::string& name_or_path);

// Per-frame features of windows, channel-major: rot6d [B,T,J,6] and root
// [B,T,3] -> [B, 6J+3, T] (channel 6j+c is joint j's 6D component c, the last
// three the root's x, y, z).
torch::Tensor deepphase_features(const torch::Tensor& rot6d, const torch::Tensor& root);
// The inverse: [B, 6J+3, T] -> (rot6d [B,T,J,6], root [B,T,3]).
std::pair<torch::Tensor, torch::Tensor> deepphase_split_features(const torch::Tensor& features);

struct DeepPhaseOutput {
  torch::Tensor reconstruction;  // [B,F,N]
  torch::Tensor latent;          // [B,M,N] encoder output, before the FFT layer
  torch::Tensor signal;          // [B,M,N] the rebuilt sinusoids the decoder reads
  PhaseParams params;            // each [B,M]; frequency in Hz, shift in cycles
};

class DeepPhaseImpl : public torch::nn::Module {
 public:
  // `config` must be resolved (validate(…, true); funphase::Error otherwise).
  explicit DeepPhaseImpl(DeepPhaseConfig config);

  // x [B,F,N] -> latent [B,M,N].
  torch::Tensor encode(const torch::Tensor& x);
  // latent -> (s, a, f [Hz], b), each [B,M]. Differentiable.
  PhaseParams phase(const torch::Tensor& latent);
  // (s, a, f, b) -> [B,M,N] a·sin(2π(f·t − s)) + b on time_grid().
  torch::Tensor rebuild(const PhaseParams& params) const;
  // signal [B,M,N] -> [B,F,N].
  torch::Tensor decode(const torch::Tensor& signal);
  DeepPhaseOutput forward(const torch::Tensor& x);

  // Centred frame times t_n = (n − (N−1)/2) / fps, [N].
  static torch::Tensor time_grid(int64_t frames, double fps, const torch::TensorOptions& options);
  // (a·sin 2πs, a·cos 2πs) per channel, interleaved: [B,2M] (as PhaseLayer::manifold).
  static torch::Tensor manifold(const PhaseParams& params) { return PhaseLayerImpl::manifold(params); }

  const DeepPhaseConfig& config() const { return config_; }
  int64_t parameter_count() const;
  // The FFT layer and its per-channel shift regressor (frequencies of its own
  // forward() are in cycles per 2π; phase() converts them to Hz).
  PhaseLayer& phase_layer() { return phase_; }

 private:
  torch::Tensor conv(torch::nn::Conv1d& layer, const torch::Tensor& x) const;  // "same"-length conv

  DeepPhaseConfig config_;
  torch::nn::Conv1d enc1{nullptr}, enc2{nullptr}, dec1{nullptr}, dec2{nullptr};
  torch::nn::LayerNorm enc_norm{nullptr}, dec_norm{nullptr};
  PhaseLayer phase_{nullptr};
};
TORCH_MODULE(DeepPhase);

}  // namespace funphase::nn
