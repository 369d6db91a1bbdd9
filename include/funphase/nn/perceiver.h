// Perceiver encoder and decoder (paper §4.1, FunDiff-style).
//
// Encoder: L learned latents (init N(0, 0.01²)) cross-attend to the input
// tokens, then `depth` self-attention blocks; this pair repeats `blocks`
// times; a final LayerNorm. Tokens [B,N,d] (+ key mask [B,N]) -> [B,L,d].
//
// Decoder: every query attends to the latents only (never to other queries),
// through `blocks` cross-attention blocks, then LayerNorm and an MLP head.
// Queries [B,Nq,d], latents [B,L,d] -> [B,Nq,out]. Since queries are
// independent, any set of (time, joint) queries decodes in one batched call
// and a subset of queries gives the same rows as the full set.
#pragma once

#include <cstdint>
#include <optional>
#include <vector>

#include <torch/nn/module.h>
#include <torch/nn/modules/container/modulelist.h>
#include <torch/nn/modules/normalization.h>

#include "funphase/nn/attention.h"

namespace funphase::nn {

class PerceiverEncoderImpl : public torch::nn::Module {
 public:
  PerceiverEncoderImpl(int64_t dim, int64_t latents, int64_t blocks, int64_t depth, int64_t heads,
                       double mlp_ratio);
  torch::Tensor forward(const torch::Tensor& tokens, const std::optional<torch::Tensor>& key_mask = std::nullopt);
  // The learned latent array [L,d].
  torch::Tensor latents;

 private:
  torch::nn::ModuleList layers{nullptr};  // cross, self x depth, cross, ...
  torch::nn::LayerNorm final_norm{nullptr};
};
TORCH_MODULE(PerceiverEncoder);

class PerceiverDecoderImpl : public torch::nn::Module {
 public:
  PerceiverDecoderImpl(int64_t dim, int64_t blocks, int64_t heads, double mlp_ratio, int64_t out_dim);
  torch::Tensor forward(const torch::Tensor& queries, const torch::Tensor& latents);
  // What depends on the latents only, once: each block's prepared context
  // (attention.h). forward(q, latents) is forward_prepared(q, prepare(latents)).
  std::vector<PreparedContext> prepare(const torch::Tensor& latents);
  torch::Tensor forward_prepared(const torch::Tensor& queries, const std::vector<PreparedContext>& prepared);

 private:
  torch::nn::ModuleList layers{nullptr};
  torch::nn::LayerNorm final_norm{nullptr};
  Mlp head{nullptr};
};
TORCH_MODULE(PerceiverDecoder);

}  // namespace funphase::nn
