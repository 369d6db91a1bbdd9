#include "funphase/nn/funphase_model.h"

#include "funphase/nn/frame_interpolation.h"

#include <torch/torch.h>

namespace funphase::nn {
namespace {

// Same-length circular convolution for any kernel size: pad (K-1)/2 on the
// left and the rest on the right, wrapping around the latent axis.
torch::Tensor circular_conv(torch::nn::Conv1d& conv, const torch::Tensor& x) {
  const int64_t kernel = conv->options.kernel_size()->at(0);
  const int64_t left = (kernel - 1) / 2, right = kernel - 1 - left;
  if (kernel == 1) return conv(x);
  namespace F = torch::nn::functional;
  return conv(F::pad(x, F::PadFuncOptions({left, right}).mode(torch::kCircular)));
}

// linear(cat(parts, -1)) without the concatenation: each part times its own
// columns of the weight, the products summed by broadcasting. Parts may
// broadcast against each other (a per-joint code [B,1,J,c] beside a
// per-frame time code [B,T,1,k]), so a part shared by many tokens is
// multiplied once, not once per token. The same function as the
// concatenation, up to float rounding of the sum.
torch::Tensor linear_of_concat(const torch::nn::Linear& linear, const std::vector<torch::Tensor>& parts) {
  const torch::Tensor& weight = linear->weight;  // [out, sum of part widths]
  torch::Tensor sum;
  int64_t column = 0;
  for (size_t i = 0; i < parts.size(); ++i) {
    const int64_t width = parts[i].size(-1);
    torch::Tensor w = weight.narrow(1, column, width);
    torch::Tensor product = i == 0 ? torch::nn::functional::linear(parts[i], w, linear->bias)
                                   : torch::nn::functional::linear(parts[i], w);
    sum = i == 0 ? product : sum + product;
    column += width;
  }
  TORCH_CHECK(column == weight.size(1), "linear_of_concat: parts of ", column, " features for a Linear of ",
              weight.size(1));
  return sum;
}

}  // namespace

torch::Tensor root_velocity(const torch::Tensor& root, const torch::Tensor& times) {
  TORCH_CHECK(root.dim() == 3 && times.dim() == 2 && root.size(0) == times.size(0) && root.size(1) == times.size(1),
              "root_velocity: root [B,T,3] and times [B,T] expected");
  const int64_t frames = root.size(1);
  if (frames < 2) return torch::zeros_like(root);
  auto dt = (times.slice(1, 1) - times.slice(1, 0, -1)).clamp_min(1e-6).unsqueeze(-1);  // [B,T-1,1]
  auto forward = (root.slice(1, 1) - root.slice(1, 0, -1)) / dt;                         // [B,T-1,3]
  return torch::cat({forward, forward.slice(1, -1)}, 1);
}

FunPhaseImpl::FunPhaseImpl(FunPhaseConfig config)
    : config_((config.validate(config.preset.empty() ? "config" : config.preset), std::move(config))),
      time_encoding_(config_.time_frequencies, config_.time_min_freq, config_.time_max_freq) {
  const auto& c = config_;
  const int64_t time_dim = time_encoding_.dim();
  const int64_t tokens = c.joint_latents + c.root_latents;
  const int64_t root_features = c.root_velocity_input ? 6 : 3;
  if (c.latent_from_frames) {
    // The reader's first head sees about one latent sample's spacing.
    const double spacing = c.window_seconds / static_cast<double>(c.latent_length);
    const auto hidden = [&](int64_t dim) { return static_cast<int64_t>(std::lround(dim * c.mlp_ratio)); };
    joint_frame_embed = register_module("joint_frame_embed", torch::nn::Linear(6 + c.joint_code_dim, c.joint_dim));
    joint_frame_mlp = register_module("joint_frame_mlp", Mlp(c.joint_dim, hidden(c.joint_dim), c.joint_dim));
    root_frame_mlp = register_module("root_frame_mlp", Mlp(6, hidden(c.root_dim), c.root_dim));
    joint_frame_reader = register_module("joint_frame_reader",
                                         LocalTimeReader(c.joint_dim, c.heads, c.joint_latents, spacing));
    root_frame_reader =
        register_module("root_frame_reader", LocalTimeReader(c.root_dim, c.heads, c.root_latents, spacing));
  } else {
    joint_embed = register_module("joint_embed", torch::nn::Linear(6 + c.joint_code_dim + time_dim, c.joint_dim));
    root_embed = register_module("root_embed", torch::nn::Linear(root_features + time_dim, c.root_dim));
    joint_encoder = register_module(
        "joint_encoder", PerceiverEncoder(c.joint_dim, c.joint_latents, c.joint_encoder_blocks, c.encoder_depth,
                                          c.heads, c.mlp_ratio));
    root_encoder = register_module(
        "root_encoder",
        PerceiverEncoder(c.root_dim, c.root_latents, c.root_encoder_blocks, c.encoder_depth, c.heads, c.mlp_ratio));
  }
  if (c.latent_time_queries) {
    joint_time_query = register_module("joint_time_query", Mlp(time_dim, c.joint_dim, c.joint_dim));
    root_time_query = register_module("root_time_query", Mlp(time_dim, c.root_dim, c.root_dim));
    joint_time_reader = register_module(
        "joint_time_reader", PerceiverDecoder(c.joint_dim, 1, c.heads, c.mlp_ratio, c.joint_latents));
    root_time_reader = register_module(
        "root_time_reader", PerceiverDecoder(c.root_dim, 1, c.heads, c.mlp_ratio, c.root_latents));
  } else if (!c.latent_from_frames) {
    joint_to_latent = register_module("joint_to_latent", torch::nn::Linear(c.joint_dim, c.latent_length));
    root_to_latent = register_module("root_to_latent", torch::nn::Linear(c.root_dim, c.latent_length));
  }
  bottleneck = register_module("bottleneck", torch::nn::Conv1d(torch::nn::Conv1dOptions(tokens, c.channels,
                                                                                          c.bottleneck_kernel)));
  unbottleneck = register_module(
      "unbottleneck", torch::nn::Conv1d(torch::nn::Conv1dOptions(c.channels, tokens, c.bottleneck_kernel)));
  if (c.use_phase) phase_ = register_module("phase", PhaseLayer(c.channels, c.latent_length));
  // Decoder tokens: one per curve (a Linear over its N samples), or with
  // equivariant_decoder one per sample (a Linear over its curves' values).
  latent_to_joint = register_module(
      "latent_to_joint", torch::nn::Linear(c.equivariant_decoder ? c.joint_latents : c.latent_length, c.joint_dim));
  latent_to_root = register_module(
      "latent_to_root", torch::nn::Linear(c.equivariant_decoder ? c.root_latents : c.latent_length, c.root_dim));
  const int64_t query_time = (c.equivariant_decoder ? 0 : time_dim) + (c.latent_at_query_time ? c.channels : 0);
  joint_query = register_module("joint_query", Mlp(c.joint_code_dim + query_time, c.joint_dim, c.joint_dim));
  root_query = register_module("root_query", Mlp(query_time, c.root_dim, c.root_dim));
  joint_decoder = register_module("joint_decoder",
                                  PerceiverDecoder(c.joint_dim, c.joint_decoder_blocks, c.heads, c.mlp_ratio, 6));
  root_decoder = register_module("root_decoder",
                                 PerceiverDecoder(c.root_dim, c.root_decoder_blocks, c.heads, c.mlp_ratio, 3));
  if (c.root_trend) root_trend = register_module("root_trend", torch::nn::Linear(c.root_dim, 3));
  xavier_init(*this);
}

torch::Tensor latent_at_times(const torch::Tensor& decoder_latent, const torch::Tensor& times, double window_seconds) {
  TORCH_CHECK(decoder_latent.dim() == 3 && times.dim() == 2 && times.size(0) == decoder_latent.size(0),
              "latent_at_times: latent [B,C,N] and times [B,Q] expected");
  const int64_t batch = decoder_latent.size(0), channels = decoder_latent.size(1), n = decoder_latent.size(2);
  auto position = times * (static_cast<double>(n) / window_seconds);  // [B,Q]
  auto below = position.floor();
  auto weight = (position - below).unsqueeze(1);                            // [B,1,Q]
  auto lo = below.to(torch::kInt64).remainder(n), hi = (lo + 1).remainder(n);
  const int64_t q = times.size(1);
  auto gather = [&](const torch::Tensor& index) {
    return decoder_latent.gather(2, index.unsqueeze(1).expand({batch, channels, q}));
  };
  auto value = gather(lo) * (1 - weight) + gather(hi) * weight;  // [B,C,Q]
  return value.transpose(1, 2);                                   // [B,Q,C]
}

torch::Tensor FunPhaseImpl::model_tensor(const torch::Tensor& t) const {
  return t.is_floating_point() ? t.to(bottleneck->weight.scalar_type()) : t;
}

EncodeResult FunPhaseImpl::encode(const MotionInput& input) {
  const auto& c = config_;
  TORCH_CHECK(input.rot6d.dim() == 4 && input.rot6d.size(3) == 6, "FunPhase::encode: rot6d [B,T,J,6] expected, got ",
              input.rot6d.sizes());
  const int64_t batch = input.rot6d.size(0), frames = input.rot6d.size(1), joints = input.rot6d.size(2);
  TORCH_CHECK(input.root.dim() == 3 && input.root.size(0) == batch && input.root.size(1) == frames &&
                  input.root.size(2) == 3,
              "FunPhase::encode: root [B,T,3] expected, got ", input.root.sizes());
  TORCH_CHECK(input.times.dim() == 2 && input.times.size(0) == batch && input.times.size(1) == frames,
              "FunPhase::encode: times [B,T] expected, got ", input.times.sizes());
  TORCH_CHECK(input.joint_codes.dim() == 3 && input.joint_codes.size(0) == batch &&
                  input.joint_codes.size(1) == joints && input.joint_codes.size(2) == c.joint_code_dim,
              "FunPhase::encode: joint_codes [B,J,", c.joint_code_dim, "] expected, got ", input.joint_codes.sizes());
  std::optional<torch::Tensor> joint_mask;
  if (input.joint_mask.defined()) {
    TORCH_CHECK(input.joint_mask.dim() == 2 && input.joint_mask.size(0) == batch && input.joint_mask.size(1) == joints,
                "FunPhase::encode: joint_mask [B,J] expected, got ", input.joint_mask.sizes());
    joint_mask = input.joint_mask.to(torch::kBool);
    TORCH_CHECK(joint_mask->any(1).all().item<bool>(), "FunPhase::encode: every window needs at least one real joint");
  }
  // Tokens become the convolution's channels, the latent axis its length.
  torch::Tensor stacked =
      c.latent_from_frames ? curves_from_frames(input, joint_mask) : curves_from_latents(input, joint_mask);
  EncodeResult result;
  result.latent = circular_conv(bottleneck, stacked);  // [B,C,N]
  if (c.use_phase) {
    result.params = phase_(result.latent);
    result.decoder_latent = phase_->rebuild(*result.params);
  } else {
    result.decoder_latent = result.latent;
  }
  return result;
}

torch::Tensor FunPhaseImpl::curves_from_latents(const MotionInput& input,
                                                const std::optional<torch::Tensor>& joint_mask) {
  const auto& c = config_;
  const int64_t batch = input.rot6d.size(0), frames = input.rot6d.size(1), joints = input.rot6d.size(2);
  torch::Tensor time_code = time_encoding_(model_tensor(input.times));  // [B,T,2K]
  // Joint tokens, one per (frame, joint), flattened frame-major: index t*J + j.
  // Embedded as Linear([6D, joint code, time code]); the code and time parts
  // are multiplied once per joint and once per frame.
  torch::Tensor joint_tokens =
      linear_of_concat(joint_embed, {model_tensor(input.rot6d), model_tensor(input.joint_codes).unsqueeze(1),
                                     time_code.unsqueeze(2)})
          .reshape({batch, frames * joints, c.joint_dim});
  std::optional<torch::Tensor> key_mask;
  if (joint_mask) key_mask = joint_mask->unsqueeze(1).expand({batch, frames, joints}).reshape({batch, frames * joints});
  torch::Tensor joint_latents = joint_encoder(joint_tokens, key_mask);  // [B,Lj,dj]
  torch::Tensor root = model_tensor(input.root);
  if (c.root_velocity_input) root = torch::cat({root, root_velocity(root, model_tensor(input.times))}, -1);
  torch::Tensor root_latents = root_encoder(root_embed(torch::cat({root, time_code}, -1)));  // [B,Lr,dr]
  const torch::Tensor axis_code = c.latent_time_queries ? latent_axis_code(batch) : torch::Tensor();
  return torch::cat({joint_curves(joint_latents, axis_code), root_curves(root_latents, axis_code)}, 1);
}

torch::Tensor FunPhaseImpl::curves_from_frames(const MotionInput& input,
                                               const std::optional<torch::Tensor>& joint_mask) {
  torch::Tensor times = model_tensor(input.times);
  torch::Tensor rot6d = model_tensor(input.rot6d);
  torch::Tensor root = model_tensor(input.root);
  const torch::Tensor samples = latent_axis_times();
  if (config_.frame_interpolation) {
    // The frames first resampled to the latent axis's times, so that sparse
    // keyframes reach every sample as a motion between them (as SLERP
    // in-betweening reads them), not as the nearest keyframe's pose.
    rot6d = interpolate_frames(rot6d, times, samples);                          // [B,N,J,6]
    root = interpolate_frames(root, times, samples);                            // [B,N,3]
    times = samples.to(times.dtype()).unsqueeze(0).expand({rot6d.size(0), samples.size(0)});  // [B,N]
  }
  // Each (frame, joint) token through Linear([6D, joint code]) and GELU,
  // then averaged over the frame's real joints: a per-frame summary that any
  // skeleton gives, with no absolute time in it.
  torch::Tensor tokens = torch::gelu(
      linear_of_concat(joint_frame_embed, {rot6d, model_tensor(input.joint_codes).unsqueeze(1)}));  // [B,T,J,dj]
  torch::Tensor pooled;
  if (joint_mask) {
    torch::Tensor weight = joint_mask->to(tokens.dtype()).unsqueeze(1).unsqueeze(-1);  // [B,1,J,1]
    pooled = (tokens * weight).sum(2) / weight.sum(2);
  } else {
    pooled = tokens.mean(2);
  }
  torch::Tensor root_frames = root_frame_mlp(torch::cat({root, root_velocity(root, times)}, -1));  // [B,T,dr]
  torch::Tensor joint = joint_frame_reader(joint_frame_mlp(pooled), times, samples);  // [B,N,Lj]
  torch::Tensor root_curves = root_frame_reader(root_frames, times, samples);      // [B,N,Lr]
  return torch::cat({joint.transpose(1, 2), root_curves.transpose(1, 2)}, 1);
}

torch::Tensor FunPhaseImpl::latent_axis_times() const {
  return torch::arange(config_.latent_length, bottleneck->weight.options()) *
         (config_.window_seconds / static_cast<double>(config_.latent_length));
}

torch::Tensor FunPhaseImpl::latent_axis_code(int64_t batch) {
  const auto& c = config_;
  return time_encoding_(latent_axis_times().unsqueeze(0)).expand({batch, c.latent_length, -1});  // [B,N,2K]
}

torch::Tensor FunPhaseImpl::joint_curves(const torch::Tensor& joint_latents, const torch::Tensor& axis_code) {
  if (!config_.latent_time_queries) return joint_to_latent(joint_latents);        // [B,Lj,N]
  return joint_time_reader(joint_time_query(axis_code), joint_latents).transpose(1, 2);  // [B,N,Lj] -> [B,Lj,N]
}

torch::Tensor FunPhaseImpl::root_curves(const torch::Tensor& root_latents, const torch::Tensor& axis_code) {
  if (!config_.latent_time_queries) return root_to_latent(root_latents);
  return root_time_reader(root_time_query(axis_code), root_latents).transpose(1, 2);
}

torch::Tensor FunPhaseImpl::latent_from_params(const PhaseParams& params) {
  PhaseParams cast{model_tensor(params.shift), model_tensor(params.amplitude), model_tensor(params.frequency),
                   model_tensor(params.offset)};
  return PhaseLayerImpl::rebuild(cast, config_.latent_length);
}

DecoderState FunPhaseImpl::prepare_decode(const torch::Tensor& decoder_latent) {
  const auto& c = config_;
  TORCH_CHECK(decoder_latent.dim() == 3 && decoder_latent.size(1) == c.channels &&
                  decoder_latent.size(2) == c.latent_length,
              "FunPhase::decode: latent [B,", c.channels, ",", c.latent_length, "] expected, got ",
              decoder_latent.sizes());
  DecoderState state;
  state.decoder_latent = model_tensor(decoder_latent);
  torch::Tensor tokens = circular_conv(unbottleneck, state.decoder_latent);  // [B,Lj+Lr,N]
  auto parts = tokens.split_with_sizes({c.joint_latents, c.root_latents}, 1);
  if (c.equivariant_decoder) {  // tokens per sample: [B,N,Lj] / [B,N,Lr]
    parts[0] = parts[0].transpose(1, 2);
    parts[1] = parts[1].transpose(1, 2);
  }
  torch::Tensor root_latents = latent_to_root(parts[1]);  // [B,Lr,dr] ([B,N,dr])
  state.joint = joint_decoder->prepare(latent_to_joint(parts[0]));  // from [B,Lj,dj] ([B,N,dj])
  state.root = root_decoder->prepare(root_latents);
  if (c.root_trend) state.root_velocity = root_trend(root_latents.mean(1));  // [B,3]
  return state;
}

DecodeOutput FunPhaseImpl::decode(const torch::Tensor& decoder_latent, const DecodeQuery& query) {
  return decode(prepare_decode(decoder_latent), query);
}

DecodeOutput FunPhaseImpl::decode(const DecoderState& state, const DecodeQuery& query) {
  const auto& c = config_;
  TORCH_CHECK(state.decoder_latent.defined() && state.joint.size() == static_cast<size_t>(c.joint_decoder_blocks) &&
                  state.root.size() == static_cast<size_t>(c.root_decoder_blocks) &&
                  state.root_velocity.defined() == c.root_trend,
              "FunPhase::decode: the state was not prepared by this model's prepare_decode");
  const int64_t batch = state.decoder_latent.size(0);
  TORCH_CHECK(query.times.dim() == 2 && query.times.size(0) == batch, "FunPhase::decode: times [B,Q] expected, got ",
              query.times.sizes());
  TORCH_CHECK(query.joint_codes.dim() == 3 && query.joint_codes.size(0) == batch &&
                  query.joint_codes.size(2) == c.joint_code_dim,
              "FunPhase::decode: joint_codes [B,Jq,", c.joint_code_dim, "] expected, got ", query.joint_codes.sizes());
  const int64_t q_count = query.times.size(1), jq = query.joint_codes.size(1);

  torch::Tensor times = model_tensor(query.times);
  // What a query knows of its time: the Fourier code [B,Q,2K] and/or the
  // latent read there [B,Q,C] (equivariant_decoder: that reading alone).
  torch::Tensor time_code;
  if (c.latent_at_query_time) {
    torch::Tensor at_time = latent_at_times(state.decoder_latent, times, c.window_seconds);
    time_code = c.equivariant_decoder ? at_time : torch::cat({time_encoding_(times), at_time}, -1);
  } else {
    time_code = time_encoding_(times);
  }
  // Query (t', j') = MLP([joint code, time code]): the first layer's code
  // part once per joint, its time part once per time.
  torch::Tensor hidden = linear_of_concat(joint_query->fc1, {model_tensor(query.joint_codes).unsqueeze(1),
                                                             time_code.unsqueeze(2)});  // [B,Q,Jq,dj]
  torch::Tensor joint_queries = joint_query->fc2(torch::gelu(hidden)).reshape({batch, q_count * jq, c.joint_dim});
  DecodeOutput out;
  out.rot6d = joint_decoder->forward_prepared(joint_queries, state.joint).view({batch, q_count, jq, 6});
  out.root = root_decoder->forward_prepared(root_query(time_code), state.root);  // [B,Q,3]
  if (c.root_trend) {
    // The window's travel as a line through its centre: velocity (root
    // units per window) times the query's time from the centre.
    torch::Tensor from_centre = times / c.window_seconds - 0.5;  // [B,Q]
    out.root = out.root + from_centre.unsqueeze(-1) * state.root_velocity.unsqueeze(1);
  }
  return out;
}

DecodeOutput FunPhaseImpl::forward(const MotionInput& input, const DecodeQuery& query) {
  return decode(encode(input).decoder_latent, query);
}

int64_t FunPhaseImpl::parameter_count() const {
  int64_t total = 0;
  for (const auto& p : parameters()) total += p.numel();
  return total;
}

int64_t FunPhaseImpl::set_dropout(double p) {
  int64_t blocks = 0;
  for (auto& module : modules(/*include_self=*/false)) {
    if (auto* block = module->as<TransformerBlockImpl>()) {
      block->set_dropout(p);
      ++blocks;
    }
  }
  return blocks;
}

}  // namespace funphase::nn
