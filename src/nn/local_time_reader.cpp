#include "funphase/nn/local_time_reader.h"

#include <cmath>

#include <torch/torch.h>

namespace funphase::nn {

LocalTimeReaderImpl::LocalTimeReaderImpl(int64_t dim, int64_t heads, int64_t out_dim, double first_width)
    : heads_(heads) {
  TORCH_CHECK(heads >= 1 && dim % heads == 0, "LocalTimeReader: heads must divide dim");
  TORCH_CHECK(first_width > 0 && std::isfinite(first_width), "LocalTimeReader: first_width must be > 0 seconds");
  query = register_parameter("query", torch::zeros({heads, dim / heads}));
  torch::Tensor widths = first_width * torch::pow(2.0, torch::arange(heads, torch::kFloat));
  log_width = register_parameter("log_width", widths.log());
  // No key bias: q·bias is the same for every frame, so softmax ignores it.
  key = register_module("key", torch::nn::Linear(torch::nn::LinearOptions(dim, dim).bias(false)));
  value = register_module("value", torch::nn::Linear(dim, dim));
  out = register_module("out", torch::nn::Linear(dim, out_dim));
}

torch::Tensor LocalTimeReaderImpl::forward(const torch::Tensor& frames, const torch::Tensor& times,
                                           const torch::Tensor& sample_times) {
  TORCH_CHECK(frames.dim() == 3 && times.dim() == 2 && times.size(0) == frames.size(0) &&
                  times.size(1) == frames.size(1) && sample_times.dim() == 1,
              "LocalTimeReader: frames [B,T,d], times [B,T] and sample times [N] expected");
  const int64_t batch = frames.size(0), count = frames.size(1), dim = frames.size(2);
  const int64_t width = dim / heads_;
  auto k = key(frames).view({batch, count, heads_, width});    // [B,T,H,w]
  auto v = value(frames).view({batch, count, heads_, width});  // [B,T,H,w]
  // Content: one learned query per head, the same for every sample, so that
  // only the time term tells samples apart.
  auto content = (k * query).sum(-1).transpose(1, 2) / std::sqrt(static_cast<double>(width));  // [B,H,T]
  auto gap = times.unsqueeze(1) - sample_times.to(times.dtype()).view({1, -1, 1});           // [B,N,T]
  // σ kept within [1 ms, 100 s]: far outside what a window needs, and
  // 1/σ² stays finite (a frame exactly at a sample time would give 0·inf).
  auto inverse_var = (-2 * log_width.clamp(std::log(1e-3), std::log(100.0))).exp().view({1, heads_, 1, 1});
  auto logits = content.unsqueeze(2) - 0.5 * gap.pow(2).unsqueeze(1) * inverse_var;           // [B,H,N,T]
  auto weights = torch::softmax(logits, -1);
  auto read = torch::einsum("bhnt,bthw->bnhw", {weights, v}).reshape({batch, sample_times.size(0), dim});
  return out(read);  // [B,N,out]
}

}  // namespace funphase::nn
