// Curves over the latent axis read straight from per-frame features by
// attention whose only position term is the time between a latent sample
// and a frame: a shift-equivariant encoder head, as DeepPhase's
// convolutions over time are (config.latent_from_frames; docs/model.md).
//
//   frames [B,T,d] (features that carry no absolute time), times [B,T] s,
//   sample times [N] s  ->  [B,N,out]
//
// Per head h (d/H wide): logit(n,t) = q_h·k_t/√(d/H) − (t − τ_n)² / (2σ_h²),
// softmax over the frames, the heads' weighted values concatenated and
// projected to `out`. q_h starts at zero (each head a Gaussian smoothing at
// first) and σ_h = first_width·2^h is learned through its logarithm
// (used clamped to [1 ms, 100 s]).
// Because nothing but the time differences places a frame, moving every
// frame's time (and each sample time) by Δ leaves the output unchanged;
// with the sample times fixed, motion that moves by Δ gives curves moved
// by Δ, up to what falls off the window's ends. Frames may come at any
// times (a random subset of a window, another frame rate).
#pragma once

#include <cstdint>

#include <torch/nn/module.h>
#include <torch/nn/modules/linear.h>
#include <torch/nn/pimpl.h>

namespace funphase::nn {

class LocalTimeReaderImpl : public torch::nn::Module {
 public:
  // dim % heads == 0; first_width > 0 (seconds): σ of head 0.
  LocalTimeReaderImpl(int64_t dim, int64_t heads, int64_t out_dim, double first_width);
  // frames [B,T,dim], times [B,T] (seconds), sample_times [N] (seconds) -> [B,N,out_dim].
  torch::Tensor forward(const torch::Tensor& frames, const torch::Tensor& times, const torch::Tensor& sample_times);
  // σ_h in seconds, [heads].
  torch::Tensor widths() const { return log_width.exp(); }

  torch::Tensor query;      // [H, d/H] learned, zero at first
  torch::Tensor log_width;  // [H] log σ_h (seconds)

 private:
  int64_t heads_;
  torch::nn::Linear key{nullptr}, value{nullptr}, out{nullptr};
};
TORCH_MODULE(LocalTimeReader);

}  // namespace funphase::nn
