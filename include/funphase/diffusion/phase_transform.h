// The latent the diffusion model works on, per window: one token per
// autoencoder channel, [C, D].
//
// FunPhase runs (D = 4), with the phase transform of paper Eq. 9:
//   (a cos 2πs, a sin 2πs, probit(f / f_max), b)
// and its inverse
//   a = sqrt(x0² + x1² + ε), s = atan2(x1, x0) / 2π ∈ (−0.5, 0.5],
//   f = f_max · Φ(x2), b = x3,
// where Φ is the standard normal CDF, probit = Φ⁻¹ and
// f_max = 0.5 N / (2π) (N = latent_length; nn/phase_layer.h: the phase
// layer's frequencies lie in [1/2π, f_max]). Because probit(0) = −∞ and
// probit(1) = +∞, f / f_max is clamped to [kProbitClamp, 1 − kProbitClamp]
// first: frequencies at the bounds map to ±probit(1 − 1e-4) = ±3.719 and come
// back within f_max · 1e-4 of the bound. ε = kAmplitudeEps² keeps the
// amplitude's gradient finite at the origin; a = 0 comes back as 1e-6.
//
// Without the transform (the Table 6 ablation) the token is (s, a, f, b)
// itself; its inverse wraps s to [−0.5, 0.5), clamps a >= 0 and f to
// [0, f_max] so any sample decodes.
//
// Function AE runs (no phase layer): the token of channel c is the
// bottleneck latent's row c, D = N, with no transform.
//
// Tokens are then standardised per (channel, component) with mean and
// standard deviation over the training windows (LatentStats), stored in the
// diffusion run as latent_stats.json.
#pragma once

#include <cstdint>
#include <filesystem>

#include <torch/types.h>

#include "funphase/nn/funphase_model.h"
#include "funphase/nn/phase_layer.h"

namespace funphase::diffusion {

inline constexpr double kProbitClamp = 1e-4;
inline constexpr double kAmplitudeEps = 1e-6;

// f_max of a phase layer with latent length N: 0.5 N / (2π).
double max_frequency(int64_t latent_length);

// Φ⁻¹ and Φ elementwise (float tensors; probit of values outside (0, 1) is ±inf / nan).
torch::Tensor probit(const torch::Tensor& p);
torch::Tensor normal_cdf(const torch::Tensor& x);

// Parameters (each [..., C]) -> tokens [..., C, 4]: Eq. 9 when `transform`,
// else stacked (s, a, f, b).
torch::Tensor params_to_tokens(const nn::PhaseParams& params, double f_max, bool transform);
// Tokens [..., C, 4] -> parameters (each [..., C]), the inverse above.
nn::PhaseParams tokens_to_params(const torch::Tensor& tokens, double f_max, bool transform);

// Raw tokens [B, C, D] of an encoder result: FunPhase parameters through
// params_to_tokens, a Function AE's latent [B, C, N] as it is.
torch::Tensor encoding_tokens(const nn::EncodeResult& encoded, double f_max, bool transform);

// Per-(channel, component) standardisation.
struct LatentStats {
  torch::Tensor mean;  // [C, D] float32
  torch::Tensor std;   // [C, D] float32, floored at 1e-6 · max(1, |mean|) so constant components do not blow up

  // From tokens [B, C, D] (B >= 1).
  static LatentStats compute(const torch::Tensor& tokens);
  torch::Tensor standardize(const torch::Tensor& tokens) const;    // (x − mean) / std, [..., C, D]
  torch::Tensor destandardize(const torch::Tensor& z) const;       // z · std + mean
};

// DIR/latent_stats.json, written atomically; loading throws
// funphase::InputError naming the file when missing or malformed.
void save_latent_stats(const std::filesystem::path& dir, const LatentStats& stats);
LatentStats load_latent_stats(const std::filesystem::path& dir);

}  // namespace funphase::diffusion
