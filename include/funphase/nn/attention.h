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

// Multi-head scaled dot-product attention with its own projections:
// out = W_o · softmax(Q K^T / sqrt(d/h) + mask) V, Q = W_q x_q, [K V] = W_kv x_kv.
// Written out (instead of torch::nn::MultiheadAttention) for batch-first
// shapes without transposes and one fused key/value projection; bench_nn
// compares the two, and a test checks they agree given the same weights.
class AttentionImpl : public torch::nn::Module {
 public:
  AttentionImpl(int64_t dim, int64_t heads);
  // query [B,Nq,d], context [B,Nk,d], key_mask [B,Nk] bool (optional) -> [B,Nq,d]
  torch::Tensor forward(const torch::Tensor& query, const torch::Tensor& context,
                        const std::optional<torch::Tensor>& key_mask = std::nullopt);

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
//   x = x + Attn(LN(x), LN_kv(context))   (cross)   or   x + Attn(LN(x), LN(x))   (self)
//   x = x + MLP(LN(x))
class TransformerBlockImpl : public torch::nn::Module {
 public:
  TransformerBlockImpl(int64_t dim, int64_t heads, double mlp_ratio, bool cross);
  // context/key_mask are used by cross blocks only; a self block ignores them.
  torch::Tensor forward(const torch::Tensor& x, const torch::Tensor& context = {},
                        const std::optional<torch::Tensor>& key_mask = std::nullopt);
  bool is_cross() const { return cross_; }

 private:
  bool cross_;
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
