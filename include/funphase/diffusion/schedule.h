// The noise schedule, the v-parameterisation and DDIM (paper supp. §7.2).
//
// Timesteps are 1-based as in the paper: t ∈ {1..T}, with t = 0 the clean
// data. β_t = β_min + (t / T)(β_max − β_min) (the paper's formula, so
// β_T = β_max exactly and β_1 = β_min + (β_max − β_min)/T),
// ᾱ_t = Π_{i=1..t} (1 − β_i), ᾱ_0 = 1.
//
//   z_t = √ᾱ_t z_0 + √(1−ᾱ_t) ε          v_t = √ᾱ_t ε − √(1−ᾱ_t) z_0
//   z_0 = √ᾱ_t z_t − √(1−ᾱ_t) v          ε = √ᾱ_t v + √(1−ᾱ_t) z_t
//
// DDIM with S steps visits t_s = ⌊s T / S⌋, s = S..0, and from t = t_s to
// t' = t_{s−1}:  z_t' = √ᾱ_t' ẑ_0 + √(1 − ᾱ_t' − σ²) ε̂ + σ ε_fresh,
// σ = η √((1−ᾱ_t')/(1−ᾱ_t)) √(1 − ᾱ_t/ᾱ_t'). η = 0 is deterministic DDIM,
// η = 1 DDPM-like.
#pragma once

#include <cstdint>
#include <functional>
#include <random>
#include <vector>

#include <torch/types.h>

namespace funphase::diffusion {

class NoiseSchedule {
 public:
  // Throws funphase::Error unless T >= 1 and 0 < β_min <= β_max < 1.
  NoiseSchedule(int64_t timesteps = 1000, double beta_min = 1e-4, double beta_max = 0.02);

  int64_t timesteps() const { return T_; }
  double beta(int64_t t) const;       // t in 1..T
  double alpha_bar(int64_t t) const;  // t in 0..T (ᾱ_0 = 1)
  // ᾱ_t gathered for integer timesteps t (int64 [B]) as float32 [B].
  torch::Tensor alpha_bar(const torch::Tensor& t) const;
  // SNR_t = ᾱ_t / (1 − ᾱ_t) (t >= 1).
  double snr(int64_t t) const { return alpha_bar(t) / (1.0 - alpha_bar(t)); }

 private:
  int64_t T_;
  std::vector<double> alpha_bar_;  // [T + 1], double so ᾱ_T (~4e-5) keeps its digits
  std::vector<double> beta_;       // [T + 1], beta_[0] unused
  torch::Tensor alpha_bar_tensor_; // float32 [T + 1]
};

// Conversions; `alpha_bar` broadcasts against the latents (e.g. [B, 1, 1]).
torch::Tensor q_sample(const torch::Tensor& z0, const torch::Tensor& eps, const torch::Tensor& alpha_bar);
torch::Tensor v_target(const torch::Tensor& z0, const torch::Tensor& eps, const torch::Tensor& alpha_bar);
torch::Tensor x0_from_v(const torch::Tensor& zt, const torch::Tensor& v, const torch::Tensor& alpha_bar);
torch::Tensor eps_from_v(const torch::Tensor& zt, const torch::Tensor& v, const torch::Tensor& alpha_bar);

// Min-SNR-γ weights for a loss on v (Hang et al. 2023): min(SNR_t, γ) is the
// weight of the error in z_0; since ‖ẑ_0 − z_0‖² = (1 − ᾱ_t)‖v̂ − v‖², the
// v-loss weight is min(SNR_t, γ) / (SNR_t + 1). `alpha_bar` float [B] ->
// [B]. (The paper prints λ_t = min(SNR_t, γ) beside the v-loss; this is the
// same objective written in z_0, the form the cited paper defines.)
torch::Tensor min_snr_v_weight(const torch::Tensor& alpha_bar, double gamma);

// The DDIM timestep sequence {⌊s T / S⌋}, s = 0..S, ascending ([S + 1]
// values from 0 to T). Throws funphase::Error unless 1 <= S <= T.
std::vector<int64_t> ddim_timesteps(int64_t timesteps, int64_t steps);

// The network (or an exact denoiser in tests): v̂ for latents z_t at integer
// timestep t (the same for the whole batch).
using VelocityFn = std::function<torch::Tensor(const torch::Tensor& zt, int64_t t)>;

// Standard normal noise of `shape` (float32, CPU) drawn from `rng` (Box-Muller
// on the generator's raw output, identical on every platform).
torch::Tensor randn(std::mt19937_64& rng, torch::IntArrayRef shape);

// DDIM from z_T = `noise` (float32, any shape) to ẑ_0 with `steps` steps and
// stochasticity `eta` >= 0; fresh noise from `rng`. `on_step(done, total)`
// is called after every step when given.
torch::Tensor ddim_sample(const NoiseSchedule& schedule, const VelocityFn& velocity, const torch::Tensor& noise,
                          int64_t steps, double eta, std::mt19937_64& rng,
                          const std::function<void(int64_t, int64_t)>& on_step = {});

}  // namespace funphase::diffusion
