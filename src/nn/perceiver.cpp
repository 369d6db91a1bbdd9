#include "funphase/nn/perceiver.h"

#include <torch/torch.h>

namespace funphase::nn {

PerceiverEncoderImpl::PerceiverEncoderImpl(int64_t dim, int64_t latent_count, int64_t blocks, int64_t depth,
                                           int64_t heads, double mlp_ratio) {
  // Small initial latents (FunDiff uses std 0.01) keep the first
  // cross-attention close to uniform over the tokens.
  latents = register_parameter("latents", torch::randn({latent_count, dim}) * 0.01);
  layers = register_module("layers", torch::nn::ModuleList());
  for (int64_t b = 0; b < blocks; ++b) {
    layers->push_back(TransformerBlock(dim, heads, mlp_ratio, /*cross=*/true));
    for (int64_t s = 0; s < depth; ++s) layers->push_back(TransformerBlock(dim, heads, mlp_ratio, /*cross=*/false));
  }
  final_norm = register_module("final_norm", torch::nn::LayerNorm(torch::nn::LayerNormOptions({dim})));
}

torch::Tensor PerceiverEncoderImpl::forward(const torch::Tensor& tokens, const std::optional<torch::Tensor>& key_mask) {
  TORCH_CHECK(tokens.dim() == 3 && tokens.size(2) == latents.size(1), "PerceiverEncoder: tokens [B,N,",
              latents.size(1), "] expected, got ", tokens.sizes());
  torch::Tensor x = latents.unsqueeze(0).expand({tokens.size(0), -1, -1});
  for (const auto& layer : *layers) {
    auto* block = layer->as<TransformerBlock>();
    x = block->is_cross() ? block->forward(x, tokens, key_mask) : block->forward(x);
  }
  return layer_norm(final_norm, x);
}

PerceiverDecoderImpl::PerceiverDecoderImpl(int64_t dim, int64_t blocks, int64_t heads, double mlp_ratio,
                                           int64_t out_dim) {
  layers = register_module("layers", torch::nn::ModuleList());
  for (int64_t b = 0; b < blocks; ++b) layers->push_back(TransformerBlock(dim, heads, mlp_ratio, /*cross=*/true));
  final_norm = register_module("final_norm", torch::nn::LayerNorm(torch::nn::LayerNormOptions({dim})));
  head = register_module("head", Mlp(dim, dim, out_dim));
}

torch::Tensor PerceiverDecoderImpl::forward(const torch::Tensor& queries, const torch::Tensor& latents) {
  TORCH_CHECK(queries.dim() == 3 && latents.dim() == 3 && queries.size(0) == latents.size(0) &&
                  queries.size(2) == latents.size(2),
              "PerceiverDecoder: queries [B,Nq,d] and latents [B,L,d] expected");
  return forward_prepared(queries, prepare(latents));
}

std::vector<PreparedContext> PerceiverDecoderImpl::prepare(const torch::Tensor& latents) {
  std::vector<PreparedContext> prepared;
  for (const auto& layer : *layers) prepared.push_back(layer->as<TransformerBlock>()->prepare(latents));
  return prepared;
}

torch::Tensor PerceiverDecoderImpl::forward_prepared(const torch::Tensor& queries,
                                                     const std::vector<PreparedContext>& prepared) {
  TORCH_CHECK(prepared.size() == layers->size(), "PerceiverDecoder: one prepared context per block expected");
  torch::Tensor x = queries;
  for (size_t b = 0; b < prepared.size(); ++b) x = (*layers)[b]->as<TransformerBlock>()->forward_prepared(x, prepared[b]);
  return head(layer_norm(final_norm, x));
}

}  // namespace funphase::nn
