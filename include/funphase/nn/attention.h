// Attention building blocks shared by the Perceiver encoders and decoders.
//
// All tensors are batch-first: [B, N, d]. Key masks are bool [B, Nk],
// true = a real token that may be attended to; masked keys receive exactly
// zero attention weight (their values cannot leak into the output). Every row
// must keep at least one real key.
#pragma once

#include <cstdint>
#include <optional>

#include <torch/nn/module.h>
#include <torch/nn/modules/container/modulelist.h>
#include <torch/nn/modules/linear.h>
#include <torch/nn/modules/normalization.h>
#include <torch/nn/pimpl.h>

namespace funphase::nn {

// `norm(x)` computed in float32 whatever dtype x has: under bf16 autocast
// (runtime/precision.h) the products before it hand it bfloat16, and
// LibTorch 1.13's CPU autocast neither lists layer_norm nor accepts bf16
// input with float32 weights. Statistics in float32 is what autocast does
// for normalisations where it lists them.
inline torch::Tensor layer_norm(torch::nn::LayerNorm& norm, const torch::Tensor& x) {
  return norm(x.scalar_type() == torch::kFloat32 || x.scalar_type() == torch::kFloat64 ? x : x.to(torch::kFloat32));
}

// Multi-head scaled dot-product attention with its own projections:
// out = W_o · softmax(Q K^T / sqrt(d/h) + mask) V, Q = W_q x_q, [K V] = W_kv x_kv.
// Written out (instead of torch::nn::MultiheadAttention) for batch-first
// shapes without transposes and one fused key/value projection; bench_nn
// compares the two, and a test checks they agree given the same weights.
// One context prepared for many queries (a decoder's latents, read by every
// (time, joint) query of a window). With Nk keys, h heads and width d:
// - h·Nk <= d (the small presets: 16 latents x 4 heads at width 64): the keys
//   are folded into the query projection and the values into the output
//   projection, so attention is two [Nq, d] x [d, h·Nk] products and a
//   softmax, with no per-head products and no transposes between them;
// - otherwise (the paper preset: 64 latents x 8 heads at width 256, where
//   the folded products would be larger than the projections they replace):
//   the projected keys and values, computed once.
// Either way the same function as AttentionImpl::forward, up to float rounding.
struct PreparedContext {
  torch::Tensor query_key;       // folded: [B, d, h·Nk], W_q,hᵀ K_hᵀ / sqrt(d/h), heads side by side
  torch::Tensor query_key_bias;  // folded: [B, 1, h·Nk], b_q,h K_hᵀ / sqrt(d/h)
  torch::Tensor value_out;       // folded: [B, h·Nk, d], V_h W_o,hᵀ, heads stacked
  torch::Tensor key, value;      // not folded: [B, h, Nk, d/h] each
  int64_t keys = 0;              // Nk
  bool folded() const { return query_key.defined(); }
};

class AttentionImpl : public torch::nn::Module {
 public:
  AttentionImpl(int64_t dim, int64_t heads);
  // query [B,Nq,d], context [B,Nk,d], key_mask [B,Nk] bool (optional) -> [B,Nq,d]
  torch::Tensor forward(const torch::Tensor& query, const torch::Tensor& context,
                        const std::optional<torch::Tensor>& key_mask = std::nullopt);
  // context [B,Nk,d] -> prepared; then attend(q, prepare(c)) equals forward(q, c)
  // to float rounding (no key mask: a prepared context's keys are all real).
  PreparedContext prepare(const torch::Tensor& context);
  torch::Tensor attend(const torch::Tensor& query, const PreparedContext& context);

  int64_t heads() const { return heads_; }
  torch::nn::Linear to_query{nullptr}, to_key_value{nullptr}, to_out{nullptr};

 private:
  int64_t heads_;
};
TORCH_MODULE(Attention);

// Linear(d -> hidden) · GELU · Linear(hidden -> out).
class MlpImpl : public torch::nn::Module {
 public:
  MlpImpl(int64_t in, int64_t hidden, int64_t out);
  torch::Tensor forward(const torch::Tensor& x);
  torch::nn::Linear fc1{nullptr}, fc2{nullptr};
};
TORCH_MODULE(Mlp);

// Pre-norm transformer block:
//   x = x + D(Attn(LN(x), LN_kv(context)))   (cross)   or   x + D(Attn(LN(x), LN(x)))   (self)
//   x = x + D(MLP(LN(x)))
// D is residual dropout (each branch's output zeroed per element with
// probability dropout(), the rest scaled by 1 / (1 - p)) in training mode
// only; at p = 0, the default, and in eval mode it is the identity and draws
// nothing from torch's generator.
class TransformerBlockImpl : public torch::nn::Module {
 public:
  TransformerBlockImpl(int64_t dim, int64_t heads, double mlp_ratio, bool cross);
  // p in [0, 1); a training recipe, not part of the weights.
  void set_dropout(double p);
  double dropout() const { return dropout_; }
  // context/key_mask are used by cross blocks only; a self block ignores them.
  torch::Tensor forward(const torch::Tensor& x, const torch::Tensor& context = {},
                        const std::optional<torch::Tensor>& key_mask = std::nullopt);
  // Cross blocks: LN_kv(context) prepared for attention, and the block
  // applied to x with it (forward(x, c) == forward_prepared(x, prepare(c))
  // to float rounding).
  PreparedContext prepare(const torch::Tensor& context);
  torch::Tensor forward_prepared(const torch::Tensor& x, const PreparedContext& context);
  bool is_cross() const { return cross_; }

 private:
  torch::Tensor residual_dropout(const torch::Tensor& branch);
  bool cross_;
  double dropout_ = 0.0;
  torch::nn::LayerNorm norm_query{nullptr}, norm_context{nullptr}, norm_mlp{nullptr};
  Attention attention{nullptr};
  Mlp mlp{nullptr};
};
TORCH_MODULE(TransformerBlock);

// Re-initialises every Linear and Conv1d below `module`: xavier-uniform
// weights, zero biases (the reference notes' finding: default init sat at the
// mean pose much longer). LayerNorms keep (1, 0).
void xavier_init(torch::nn::Module& module);

}  // namespace funphase::nn
