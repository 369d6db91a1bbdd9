#include "funphase/nn/attention.h"

#include <cmath>
#include <limits>

#include <torch/torch.h>

namespace funphase::nn {

AttentionImpl::AttentionImpl(int64_t dim, int64_t heads) : heads_(heads) {
  TORCH_CHECK(heads >= 1 && dim % heads == 0, "Attention: dim ", dim, " not divisible by heads ", heads);
  to_query = register_module("to_query", torch::nn::Linear(dim, dim));
  to_key_value = register_module("to_key_value", torch::nn::Linear(dim, 2 * dim));
  to_out = register_module("to_out", torch::nn::Linear(dim, dim));
}

namespace {

// softmax(q kᵀ / sqrt(d/h) + mask) v over heads, q [B,h,Nq,e], k and v
// [B,h,Nk,e] -> [B,Nq,h·e].
torch::Tensor attend_heads(const torch::Tensor& q, const torch::Tensor& k, const torch::Tensor& v,
                           const std::optional<torch::Tensor>& key_mask) {
  const int64_t batch = q.size(0), heads = q.size(1), nq = q.size(2), nk = k.size(2), head_dim = q.size(3);
  torch::Tensor scores = torch::matmul(q, k.transpose(-2, -1)) * (1.0 / std::sqrt(static_cast<double>(head_dim)));
  if (key_mask && key_mask->defined()) {
    TORCH_CHECK(key_mask->dim() == 2 && key_mask->size(0) == batch && key_mask->size(1) == nk,
                "Attention: key_mask must be [B,Nk]");
    // -inf makes the softmax weight of a padded key exactly zero.
    torch::Tensor blocked = key_mask->logical_not().view({batch, 1, 1, nk});
    scores = scores.masked_fill(blocked, -std::numeric_limits<double>::infinity());
  }
  torch::Tensor weights = torch::softmax(scores, -1);
  return torch::matmul(weights, v).transpose(1, 2).reshape({batch, nq, heads * head_dim});
}

}  // namespace

torch::Tensor AttentionImpl::forward(const torch::Tensor& query, const torch::Tensor& context,
                                     const std::optional<torch::Tensor>& key_mask) {
  TORCH_CHECK(query.dim() == 3 && context.dim() == 3 && query.size(0) == context.size(0),
              "Attention: query [B,Nq,d] and context [B,Nk,d] expected");
  const int64_t batch = query.size(0), nq = query.size(1), nk = context.size(1), dim = query.size(2);
  const int64_t head_dim = dim / heads_;
  // [B,N,d] -> [B,h,N,d/h]
  torch::Tensor q = to_query(query).view({batch, nq, heads_, head_dim}).transpose(1, 2);
  torch::Tensor kv = to_key_value(context).view({batch, nk, 2, heads_, head_dim});
  torch::Tensor k = kv.select(2, 0).transpose(1, 2);
  torch::Tensor v = kv.select(2, 1).transpose(1, 2);
  return to_out(attend_heads(q, k, v, key_mask));
}

PreparedContext AttentionImpl::prepare(const torch::Tensor& context) {
  TORCH_CHECK(context.dim() == 3, "Attention: context [B,Nk,d] expected");
  const int64_t batch = context.size(0), nk = context.size(1), dim = context.size(2);
  const int64_t head_dim = dim / heads_;
  torch::Tensor kv = to_key_value(context).view({batch, nk, 2, heads_, head_dim});
  torch::Tensor k = kv.select(2, 0), v = kv.select(2, 1);                   // [B,Nk,h,e]
  PreparedContext prepared;
  prepared.keys = nk;
  if (heads_ * nk > dim) {
    prepared.key = k.transpose(1, 2);  // [B,h,Nk,e]
    prepared.value = v.transpose(1, 2);
    return prepared;
  }
  const double scale = 1.0 / std::sqrt(static_cast<double>(head_dim));
  torch::Tensor wq = to_query->weight.view({heads_, head_dim, dim});        // [h,e,i]: head h's rows
  torch::Tensor bq = to_query->bias.view({heads_, head_dim});               // [h,e]
  torch::Tensor wo = to_out->weight.view({dim, heads_, head_dim});          // [o,h,e]: head h's columns
  // score[b,q,h,n] = Σ_i x[b,q,i] Σ_e wq[h,e,i] k[b,n,h,e] + Σ_e bq[h,e] k[b,n,h,e]
  prepared.query_key = torch::einsum("hei,bnhe->bihn", {wq, k}).reshape({batch, dim, heads_ * nk}) * scale;
  prepared.query_key_bias = torch::einsum("he,bnhe->bhn", {bq, k}).reshape({batch, 1, heads_ * nk}) * scale;
  // out[b,q,o] = Σ_h,n w[b,q,h,n] Σ_e v[b,n,h,e] wo[o,h,e] + b_o[o]
  prepared.value_out = torch::einsum("bnhe,ohe->bhno", {v, wo}).reshape({batch, heads_ * nk, dim});
  return prepared;
}

torch::Tensor AttentionImpl::attend(const torch::Tensor& query, const PreparedContext& context) {
  const torch::Tensor& reference = context.folded() ? context.query_key : context.key;
  TORCH_CHECK(query.dim() == 3 && reference.defined() && query.size(0) == reference.size(0),
              "Attention: query [B,Nq,d] of the prepared context's batch expected");
  const int64_t batch = query.size(0), nq = query.size(1), dim = query.size(2);
  if (!context.folded()) {
    torch::Tensor q = to_query(query).view({batch, nq, heads_, dim / heads_}).transpose(1, 2);
    return to_out(attend_heads(q, context.key, context.value, std::nullopt));
  }
  TORCH_CHECK(query.size(2) == context.query_key.size(1), "Attention: query width ", query.size(2),
              " against a context prepared at width ", context.query_key.size(1));
  torch::Tensor scores = torch::baddbmm(context.query_key_bias, query, context.query_key);  // [B,Nq,h·Nk]
  torch::Tensor weights = torch::softmax(scores.view({batch, nq, heads_, context.keys}), -1)
                              .view({batch, nq, heads_ * context.keys});
  return torch::baddbmm(to_out->bias.view({1, 1, dim}), weights, context.value_out);  // [B,Nq,d]
}

MlpImpl::MlpImpl(int64_t in, int64_t hidden, int64_t out) {
  fc1 = register_module("fc1", torch::nn::Linear(in, hidden));
  fc2 = register_module("fc2", torch::nn::Linear(hidden, out));
}

torch::Tensor MlpImpl::forward(const torch::Tensor& x) { return fc2(torch::gelu(fc1(x))); }

TransformerBlockImpl::TransformerBlockImpl(int64_t dim, int64_t heads, double mlp_ratio, bool cross)
    : cross_(cross) {
  const int64_t hidden = std::max<int64_t>(1, static_cast<int64_t>(std::llround(mlp_ratio * dim)));
  norm_query = register_module("norm_query", torch::nn::LayerNorm(torch::nn::LayerNormOptions({dim})));
  if (cross_) {
    norm_context = register_module("norm_context", torch::nn::LayerNorm(torch::nn::LayerNormOptions({dim})));
  }
  attention = register_module("attention", Attention(dim, heads));
  norm_mlp = register_module("norm_mlp", torch::nn::LayerNorm(torch::nn::LayerNormOptions({dim})));
  mlp = register_module("mlp", Mlp(dim, hidden, dim));
}

void TransformerBlockImpl::set_dropout(double p) {
  TORCH_CHECK(p >= 0 && p < 1, "TransformerBlock: dropout must be in [0, 1), got ", p);
  dropout_ = p;
}

torch::Tensor TransformerBlockImpl::residual_dropout(const torch::Tensor& branch) {
  if (dropout_ == 0 || !is_training()) return branch;
  return torch::dropout(branch, dropout_, /*train=*/true);
}

torch::Tensor TransformerBlockImpl::forward(const torch::Tensor& x, const torch::Tensor& context,
                                            const std::optional<torch::Tensor>& key_mask) {
  torch::Tensor h = layer_norm(norm_query, x);
  if (cross_) {
    TORCH_CHECK(context.defined(), "TransformerBlock: a cross block needs a context");
    h = x + residual_dropout(attention(h, layer_norm(norm_context, context), key_mask));
  } else {
    h = x + residual_dropout(attention(h, h));
  }
  return h + residual_dropout(mlp(layer_norm(norm_mlp, h)));
}

PreparedContext TransformerBlockImpl::prepare(const torch::Tensor& context) {
  TORCH_CHECK(cross_, "TransformerBlock: only a cross block has a context");
  return attention->prepare(layer_norm(norm_context, context));
}

torch::Tensor TransformerBlockImpl::forward_prepared(const torch::Tensor& x, const PreparedContext& context) {
  torch::Tensor h = x + residual_dropout(attention->attend(layer_norm(norm_query, x), context));
  return h + residual_dropout(mlp(layer_norm(norm_mlp, h)));
}

void xavier_init(torch::nn::Module& module) {
  torch::NoGradGuard no_grad;
  auto init_one = [](torch::nn::Module& m) {
    if (auto* linear = m.as<torch::nn::Linear>()) {
      torch::nn::init::xavier_uniform_(linear->weight);
      if (linear->bias.defined()) torch::nn::init::zeros_(linear->bias);
    } else if (auto* conv = m.as<torch::nn::Conv1d>()) {
      torch::nn::init::xavier_uniform_(conv->weight);
      if (conv->bias.defined()) torch::nn::init::zeros_(conv->bias);
    }
  };
  // include_self=false: `module` may be under construction (not yet owned by a shared_ptr).
  init_one(module);
  for (auto& child : module.modules(/*include_self=*/false)) init_one(*child);
}

}  // namespace funphase::nn
