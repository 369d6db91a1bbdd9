// The FunPhase autoencoder (paper §4.1, supp. §7.1) and its Function-AE
// ablation (config.use_phase = false: same network, no phase layer).
//
//   joint tokens (t,j): Linear([6D, joint code, time enc]) -> d_j ─ PerceiverEncoder -> [B,Lj,dj] ─ Linear -> [B,Lj,N] ┐
//   root tokens  (t):   Linear([root (, velocity), time enc]) -> d_r ─ PerceiverEncoder -> [B,Lr,dr] ─ Linear -> [B,Lr,N] ┤ cat
//                       (latent_time_queries: instead of each Linear, N queries at times n/N of the window
//                        read the latents: PerceiverDecoder(MLP(time enc)) -> [B,N,Lj] / [B,N,Lr], transposed)
//                       (latent_from_frames: no Perceiver encoders; per frame, mean over joints of
//                        GELU(Linear([6D, joint code])) then an MLP, and MLP([root, velocity]), each read at
//                        n·window/N by a LocalTimeReader (relative-time attention) -> [B,N,Lj] / [B,N,Lr];
//                        frame_interpolation: the frames first linearly resampled to those times)
//   Conv1d(Lj+Lr -> C, kernel K, circular) over the latent axis -> latent [B,C,N]
//   phase layer: latent -> (s,a,f,b) [B,C] each -> a·sin(2π(f·τ − s)) + b [B,C,N]    (FunPhase only)
//   Conv1d(C -> Lj+Lr, kernel K, circular) -> split -> Linear -> [B,Lj,dj], [B,Lr,dr]
//                          (equivariant_decoder: one token per latent sample instead, Linear(Lj -> dj) / Linear(Lr -> dr))
//   joint queries (t',j'): MLP([joint code, time enc (, latent at t')]) -> PerceiverDecoder -> 6D
//                          (equivariant_decoder: no time enc, only the latent at t')
//   root queries (t'):     MLP(time enc (, latent at t'))               -> PerceiverDecoder -> 3
//                          (root_trend: + (t'/window − 0.5) · Linear(mean of root latents) -> 3)
// Shapes and conventions in docs/model.md; phase conventions in phase_layer.h.
//
// All input tensors must be on the model's device; floating inputs are cast
// to the model's dtype, so float64 joint codes from graph_encoding.h can be
// passed as they are.
#pragma once

#include <cstdint>
#include <optional>
#include <vector>

#include <torch/nn/module.h>
#include <torch/nn/modules/conv.h>
#include <torch/nn/modules/linear.h>
#include <torch/nn/pimpl.h>

#include "funphase/nn/config.h"
#include "funphase/nn/local_time_reader.h"
#include "funphase/nn/perceiver.h"
#include "funphase/nn/phase_layer.h"
#include "funphase/nn/time_encoding.h"

namespace funphase::nn {

struct MotionInput {          // one batch of windows
  torch::Tensor rot6d;        // [B,T,J,6] local joint rotations, 6D (first two columns)
  torch::Tensor root;         // [B,T,3] root positions (normalised by the data pipeline)
  torch::Tensor times;        // [B,T] seconds from window start
  torch::Tensor joint_codes;  // [B,J,joint_code_dim] graph encodings per joint
  torch::Tensor joint_mask;   // [B,J] bool, true = real joint; undefined = all real.
                              // Every element needs at least one real joint.
};

struct EncodeResult {
  torch::Tensor latent;                // [B,C,N] bottleneck output before the phase layer
  std::optional<PhaseParams> params;   // FunPhase only, each [B,C]
  torch::Tensor decoder_latent;        // [B,C,N] rebuilt sinusoids (FunPhase) or `latent` (Function AE)
};

struct DecodeQuery {
  torch::Tensor times;        // [B,Q] seconds (any values: between frames, other frame rates)
  torch::Tensor joint_codes;  // [B,Jq,joint_code_dim] the joints wanted (any subset, any order)
};

// What decoding depends on besides the queries, computed once per window by
// prepare_decode and read by every later decode of that window (a controller
// or viewer asking for one frame at a time pays the unbottleneck and the
// decoders' key/value projections once).
struct DecoderState {
  torch::Tensor decoder_latent;           // [B,C,N]
  std::vector<PreparedContext> joint, root;  // per decoder block: the latents prepared for attention
  torch::Tensor root_velocity;            // [B,3] root_trend only: travel per window
};

struct DecodeOutput {
  torch::Tensor rot6d;  // [B,Q,Jq,6] (raw 6D, not orthonormalised)
  torch::Tensor root;   // [B,Q,3]
};

// Latent curves [B,C,N] read at times [B,Q] (seconds), the N samples taken to
// span `window_seconds` circularly: sample n sits at n·window_seconds/N,
// values in between are linear. Returns [B,Q,C]. Used by the decoder of a
// config with latent_at_query_time.
torch::Tensor latent_at_times(const torch::Tensor& latent, const torch::Tensor& times, double window_seconds);

// Per-frame velocity of root [B,T,3] at increasing times [B,T] (seconds):
// forward differences, the last frame repeating the one before; zeros for a
// single frame. Units: root units per second.
torch::Tensor root_velocity(const torch::Tensor& root, const torch::Tensor& times);

class FunPhaseImpl : public torch::nn::Module {
 public:
  // Validates the config (funphase::Error naming the bad key) and builds the
  // network with xavier-uniform Linear/Conv weights and zero biases.
  explicit FunPhaseImpl(FunPhaseConfig config);

  EncodeResult encode(const MotionInput& input);
  // [B,C,N]: a·sin(2π(f·τ − s)) + b on τ_n = 2π n / N. Works for both
  // variants (e.g. to decode sampled parameters).
  torch::Tensor latent_from_params(const PhaseParams& params);
  // decode(latent, q) == decode(prepare_decode(latent), q) for every query.
  DecodeOutput decode(const torch::Tensor& decoder_latent, const DecodeQuery& query);
  DecoderState prepare_decode(const torch::Tensor& decoder_latent);
  DecodeOutput decode(const DecoderState& state, const DecodeQuery& query);
  DecodeOutput forward(const MotionInput& input, const DecodeQuery& query);

  const FunPhaseConfig& config() const { return config_; }
  int64_t parameter_count() const;
  // Residual dropout p in [0, 1) in every transformer block (attention.h),
  // in training mode only: the Perceiver encoders, the time readers of
  // latent_time_queries and the decoders (the frame reader of
  // latent_from_frames has none). A training recipe (train.dropout), so it
  // is not in config() and a model built from a config has none; returns
  // the blocks it reached.
  int64_t set_dropout(double p);
  // The phase layer; empty (is_empty() true) for the Function AE.
  PhaseLayer& phase_layer() { return phase_; }
  const FourierTimeEncoding& time_encoding() const { return time_encoding_; }

 private:
  torch::Tensor model_tensor(const torch::Tensor& t) const;  // cast floating inputs to the parameters' dtype

  FunPhaseConfig config_;
  FourierTimeEncoding time_encoding_;
  torch::nn::Linear joint_embed{nullptr}, root_embed{nullptr};
  PerceiverEncoder joint_encoder{nullptr}, root_encoder{nullptr};
  torch::nn::Linear joint_to_latent{nullptr}, root_to_latent{nullptr};
  torch::nn::Conv1d bottleneck{nullptr}, unbottleneck{nullptr};
  PhaseLayer phase_{nullptr};
  torch::nn::Linear latent_to_joint{nullptr}, latent_to_root{nullptr};
  Mlp joint_query{nullptr}, root_query{nullptr};
  PerceiverDecoder joint_decoder{nullptr}, root_decoder{nullptr};
  torch::nn::Linear root_trend{nullptr};  // config.root_trend only
  // config.latent_time_queries only (instead of joint_to_latent, root_to_latent):
  // queries at the latent axis's times and the blocks that read the latents with them.
  Mlp joint_time_query{nullptr}, root_time_query{nullptr};
  PerceiverDecoder joint_time_reader{nullptr}, root_time_reader{nullptr};
  // [B,L,d] latents -> [B,L',N] curves over the latent axis.
  torch::Tensor joint_curves(const torch::Tensor& joint_latents, const torch::Tensor& axis_code);
  torch::Tensor root_curves(const torch::Tensor& root_latents, const torch::Tensor& axis_code);
  torch::Tensor latent_axis_code(int64_t batch);  // [B,N,2K] time code of n·window_seconds/N
  torch::Tensor latent_axis_times() const;        // [N] n·window_seconds/N, seconds
  // [B,Lj+Lr,N] curves for the bottleneck: from the Perceiver latents, or
  // (latent_from_frames) from the frames themselves.
  torch::Tensor curves_from_latents(const MotionInput& input, const std::optional<torch::Tensor>& joint_mask);
  torch::Tensor curves_from_frames(const MotionInput& input, const std::optional<torch::Tensor>& joint_mask);
  // config.latent_from_frames only: per-frame features and their readers.
  torch::nn::Linear joint_frame_embed{nullptr};
  Mlp joint_frame_mlp{nullptr}, root_frame_mlp{nullptr};
  LocalTimeReader joint_frame_reader{nullptr}, root_frame_reader{nullptr};
};
TORCH_MODULE(FunPhase);

}  // namespace funphase::nn
