// The diffusion transformer (paper supp. §7.2, after DiT, Peebles & Xie):
//
//   tokens z_t [B, C, D] ─ Linear(D → d) + sinusoidal position code over the C channels
//   c = MLP([e_t; e_y; e_ctx])                 e_t = MLP(sinusoid(t)) ∈ R^time_dim
//                                              e_y = Embedding(K + 1, class_dim)   (index K = null class)
//                                              e_ctx = Linear(C·D → context_dim)(context) or a learned
//                                                      "no context" vector
//   L × block:  h += g1(c) ⊙ Attn(AdaLN1(h, c));  h += g2(c) ⊙ MLP(AdaLN2(h, c))
//               AdaLN(h, c) = (1 + γ(c)) ⊙ LayerNorm(h) + β(c)   (LayerNorm without affine)
//   final: AdaLN(h, c) ─ Linear(d → D) -> v̂ [B, C, D]
//
// The modulation layers (γ, β, gates) and the output projection start at
// zero (DiT's adaLN-Zero), so every block starts as the identity and the
// initial prediction is v̂ = 0; every other Linear is xavier-uniform with zero
// bias.
#pragma once

#include <cstdint>

#include <torch/nn/module.h>
#include <torch/nn/modules/embedding.h>
#include <torch/nn/modules/linear.h>
#include <torch/nn/modules/container/modulelist.h>
#include <torch/nn/pimpl.h>

#include "funphase/diffusion/config.h"
#include "funphase/nn/attention.h"

namespace funphase::diffusion {

// Sinusoidal embedding of (possibly fractional) positions [B] -> [B, dim]:
// [sin(p ω_k), cos(p ω_k)], ω_k = 10000^(−k/(dim/2)), k = 0..dim/2−1. dim even.
torch::Tensor sinusoidal_embedding(const torch::Tensor& positions, int64_t dim);

class DitBlockImpl : public torch::nn::Module {
 public:
  DitBlockImpl(int64_t dim, int64_t heads, double mlp_ratio, int64_t cond_dim);
  torch::Tensor forward(const torch::Tensor& h, const torch::Tensor& c);  // [B,C,d], [B,cond] -> [B,C,d]
  torch::nn::Linear modulation{nullptr};  // cond -> 6d: shift1, scale1, gate1, shift2, scale2, gate2

 private:
  int64_t dim_;
  nn::Attention attention{nullptr};
  nn::Mlp mlp{nullptr};
};
TORCH_MODULE(DitBlock);

class DiffusionTransformerImpl : public torch::nn::Module {
 public:
  // Validates the config (funphase::Error naming the key).
  explicit DiffusionTransformerImpl(DiffusionModelConfig config);

  // zt [B, C, D] float; t int64 [B] (1..T); cls int64 [B] in 0..K (K = null);
  // context [B, C, D] (standardised tokens of the partial motion) or
  // undefined; context_mask bool [B] (true = use the context) or undefined
  // (= all true when context is defined). Returns v̂ [B, C, D].
  torch::Tensor forward(const torch::Tensor& zt, const torch::Tensor& t, const torch::Tensor& cls,
                        const torch::Tensor& context = {}, const torch::Tensor& context_mask = {});

  const DiffusionModelConfig& config() const { return config_; }
  int64_t null_class() const { return config_.classes; }
  int64_t parameter_count() const;

 private:
  DiffusionModelConfig config_;
  torch::nn::Linear embed{nullptr}, out{nullptr}, final_modulation{nullptr}, context_embed{nullptr};
  nn::Mlp time_mlp{nullptr}, cond_mlp{nullptr};
  torch::nn::Embedding class_embed{nullptr};
  torch::Tensor no_context;   // [context_dim] learned
  torch::Tensor position;     // [C, d] buffer: sinusoidal code of channel index
  torch::nn::ModuleList blocks{nullptr};
};
TORCH_MODULE(DiffusionTransformer);

// ema ← d·ema + (1 − d)·model for every parameter (buffers copied), with
// d = min(decay, (1 + step) / (10 + step)) so the average follows the model
// closely in the first steps. `step` is 0-based (the step just taken).
// Returns the d used.
double ema_update(torch::nn::Module& ema, const torch::nn::Module& model, double decay, int64_t step);

}  // namespace funphase::diffusion
