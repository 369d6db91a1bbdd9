#include "funphase/diffusion/dit.h"

#include <algorithm>
#include <cmath>

#include <torch/torch.h>

#include "funphase/core/error.h"

namespace funphase::diffusion {

torch::Tensor sinusoidal_embedding(const torch::Tensor& positions, int64_t dim) {
  TORCH_CHECK(dim % 2 == 0, "sinusoidal embedding width must be even");
  const int64_t half = dim / 2;
  auto k = torch::arange(half, torch::TensorOptions().dtype(torch::kFloat32).device(positions.device()));
  auto omega = torch::exp(-std::log(10000.0) * k / static_cast<double>(half));
  auto angle = positions.to(torch::kFloat32).unsqueeze(-1) * omega;
  return torch::cat({torch::sin(angle), torch::cos(angle)}, -1);
}

namespace {
torch::Tensor layer_norm(const torch::Tensor& h) {
  return torch::layer_norm(h, {h.size(-1)}, /*weight=*/{}, /*bias=*/{}, 1e-6);
}
void zero_linear(torch::nn::Linear& linear) {
  torch::NoGradGuard no_grad;
  linear->weight.zero_();
  if (linear->bias.defined()) linear->bias.zero_();
}
}  // namespace

DitBlockImpl::DitBlockImpl(int64_t dim, int64_t heads, double mlp_ratio, int64_t cond_dim) : dim_(dim) {
  attention = register_module("attention", nn::Attention(dim, heads));
  const auto hidden = std::max<int64_t>(1, static_cast<int64_t>(std::llround(mlp_ratio * static_cast<double>(dim))));
  mlp = register_module("mlp", nn::Mlp(dim, hidden, dim));
  modulation = register_module("modulation", torch::nn::Linear(cond_dim, 6 * dim));
}

torch::Tensor DitBlockImpl::forward(const torch::Tensor& h, const torch::Tensor& c) {
  auto m = modulation(torch::silu(c)).unsqueeze(1).chunk(6, -1);  // each [B,1,d]
  auto x = layer_norm(h) * (1 + m[1]) + m[0];
  auto out = h + m[2] * attention(x, x);
  x = layer_norm(out) * (1 + m[4]) + m[3];
  return out + m[5] * mlp(x);
}

DiffusionTransformerImpl::DiffusionTransformerImpl(DiffusionModelConfig config) : config_(std::move(config)) {
  config_.validate("diffusion config");
  const auto& c = config_;
  embed = register_module("embed", torch::nn::Linear(c.token_dim, c.dim));
  position = register_buffer("position", sinusoidal_embedding(torch::arange(c.tokens), c.dim));
  time_mlp = register_module("time_mlp", nn::Mlp(c.time_dim, c.time_dim, c.time_dim));
  class_embed = register_module("class_embed", torch::nn::Embedding(c.classes + 1, c.class_dim));
  context_embed = register_module("context_embed", torch::nn::Linear(c.tokens * c.token_dim, c.context_dim));
  no_context = register_parameter("no_context", torch::zeros({c.context_dim}));
  cond_mlp = register_module("cond_mlp", nn::Mlp(c.time_dim + c.class_dim + c.context_dim, c.cond_dim, c.cond_dim));
  blocks = register_module("blocks", torch::nn::ModuleList());
  for (int64_t b = 0; b < c.blocks; ++b) blocks->push_back(DitBlock(c.dim, c.heads, c.mlp_ratio, c.cond_dim));
  final_modulation = register_module("final_modulation", torch::nn::Linear(c.cond_dim, 2 * c.dim));
  out = register_module("out", torch::nn::Linear(c.dim, c.token_dim));

  nn::xavier_init(*this);
  torch::NoGradGuard no_grad;
  class_embed->weight.normal_(0, 0.02);
  no_context.normal_(0, 0.02);
  for (auto& block : *blocks) {
    auto& linear = block->as<DitBlockImpl>()->modulation;
    zero_linear(linear);
  }
  zero_linear(final_modulation);
  zero_linear(out);
}

torch::Tensor DiffusionTransformerImpl::forward(const torch::Tensor& zt, const torch::Tensor& t,
                                                const torch::Tensor& cls, const torch::Tensor& context,
                                                const torch::Tensor& context_mask) {
  const auto& c = config_;
  TORCH_CHECK(zt.dim() == 3 && zt.size(1) == c.tokens && zt.size(2) == c.token_dim,
              "diffusion input must be [B, ", c.tokens, ", ", c.token_dim, "]");
  const int64_t B = zt.size(0);
  auto x = zt.to(embed->weight.dtype());
  auto e_t = time_mlp(sinusoidal_embedding(t.to(x.device()), c.time_dim));
  auto e_y = class_embed(cls.to(x.device(), torch::kInt64));
  auto e_ctx = no_context.unsqueeze(0).expand({B, c.context_dim});
  if (context.defined()) {
    auto embedded = context_embed(context.to(x.dtype()).reshape({B, c.tokens * c.token_dim}));
    if (context_mask.defined()) {
      e_ctx = torch::where(context_mask.to(x.device()).view({B, 1}), embedded, e_ctx);
    } else {
      e_ctx = embedded;
    }
  }
  auto cond = cond_mlp(torch::cat({e_t, e_y, e_ctx}, -1));
  auto h = embed(x) + position.unsqueeze(0);
  for (auto& block : *blocks) h = block->as<DitBlockImpl>()->forward(h, cond);
  auto m = final_modulation(torch::silu(cond)).unsqueeze(1).chunk(2, -1);
  return out(layer_norm(h) * (1 + m[1]) + m[0]);
}

int64_t DiffusionTransformerImpl::parameter_count() const {
  int64_t n = 0;
  for (const auto& p : parameters()) n += p.numel();
  return n;
}

double ema_update(torch::nn::Module& ema, const torch::nn::Module& model, double decay, int64_t step) {
  const double d = std::min(decay, (1.0 + static_cast<double>(step)) / (10.0 + static_cast<double>(step)));
  torch::NoGradGuard no_grad;
  auto target = ema.named_parameters();
  auto source = model.named_parameters();
  TORCH_CHECK(target.size() == source.size(), "EMA and model differ in parameters");
  for (const auto& item : source) {
    auto* e = target.find(item.key());
    TORCH_CHECK(e != nullptr, "EMA lacks parameter ", item.key());
    e->mul_(d).add_(item.value().detach(), 1.0 - d);
  }
  auto target_buffers = ema.named_buffers();
  for (const auto& item : model.named_buffers()) {
    if (auto* e = target_buffers.find(item.key())) e->copy_(item.value());
  }
  return d;
}

}  // namespace funphase::diffusion
