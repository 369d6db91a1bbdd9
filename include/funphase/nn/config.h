// The architecture of one FunPhase / Function-AE model, as stored in
// configs/<preset>.json. Every size a checkpoint depends on lives here, so
// (config, weights) fully define a model. See docs/model.md for the shapes.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <nlohmann/json_fwd.hpp>
#include <torch/types.h>

namespace funphase::nn {

struct FunPhaseConfig {
  std::string preset;             // name it was loaded as ("small", or the file stem)
  bool use_phase = true;          // false = Function AE: the decoder reads the bottleneck directly

  int64_t channels = 0;           // C latent channels (4C phase parameters per window)
  int64_t latent_length = 0;      // d_latent: samples of the latent axis the sinusoids live on

  int64_t joint_latents = 0;      // L_joints learned latent tokens of the joint encoder
  int64_t joint_dim = 0;          // d_joints token width
  int64_t joint_encoder_blocks = 0;  // Perceiver blocks: cross-attention + encoder_depth self-attention
  int64_t joint_decoder_blocks = 0;  // cross-attention blocks (query <- latents)
  int64_t root_latents = 0;
  int64_t root_dim = 0;
  int64_t root_encoder_blocks = 0;
  int64_t root_decoder_blocks = 0;
  int64_t encoder_depth = 1;      // self-attention blocks after each encoder cross-attention

  int64_t heads = 0;              // attention heads; joint_dim and root_dim must be multiples
  double mlp_ratio = 0;           // MLP hidden width = mlp_ratio * token width
  int64_t bottleneck_kernel = 0;  // Conv1d kernel over the latent axis, 1..latent_length, circular

  int64_t time_frequencies = 0;   // K Fourier frequencies of time -> 2K features
  double time_min_freq = 0;       // Hz
  double time_max_freq = 0;       // Hz

  int64_t joint_code_dim = 0;       // width of the per-joint graph code
  std::string joint_code = "laplacian";  // "laplacian" (one skeleton) or "heat" (mixed skeletons)
  std::vector<double> heat_times = {0.5, 1.0, 2.0, 4.0};  // heat codes: diffusion times
  int64_t heat_probes = 0;          // heat codes: probes per time; 0 = joint_code_dim / heat_times.size()
  uint64_t heat_seed = 0;           // heat codes: probe seed

  double window_seconds = 1.0;    // window length the model is trained on (data pipeline hint)
  // The decoder also reads the latent curves where a query's time falls on
  // the latent axis (taken to span one window_seconds, circularly): each
  // query gets the C values of the rebuilt sinusoids at its time, besides
  // cross-attending to all latent tokens (paper Fig. 2: "the functions are
  // evaluated at the coordinates given as input to the decoder").
  bool latent_at_query_time = false;
  // The root decoder adds a straight line to its output: a velocity read
  // from the window's root latents (their mean, one Linear) times the query's
  // time from the window's centre, (t / window_seconds − 0.5). A window's
  // root travels (a ramp from its first frame) while the latent is periodic
  // on the window; without it the decoder must build the ramp from time
  // features alone.
  bool root_trend = false;
  // The root encoder also reads the root's velocity (finite differences
  // between consecutive input frames, per second; the last frame repeats
  // the one before it): a walk's velocity is nearly constant and periodic
  // where its position is a ramp. Needs increasing input times.
  bool root_velocity_input = false;
  // The latent axis is the window's time: instead of Linear(d -> N) per
  // Perceiver latent, N queries at times n·window_seconds/N (n = 0..N-1,
  // their Fourier time code through an MLP) cross-attend to the encoder's
  // latents (one Perceiver decoder block per path) and give Lj (Lr) values
  // each, so a curve's sample n describes the motion near time n/N of the
  // window and moving the window moves the curve (as DeepPhase's
  // convolutions over time do). Off by default: docs/fidelity.md.
  bool latent_time_queries = false;
  // The curves come from the input frames instead of the Perceiver encoders:
  // per frame, the joints' tokens (6D and joint code, no time code) through
  // a Linear and GELU, averaged over the real joints, then an MLP; the root's
  // position and velocity (always, whatever root_velocity_input says) through
  // an MLP; each path read at the latent axis's
  // times n·window_seconds/N by a LocalTimeReader (local_time_reader.h),
  // whose only position term is the time between sample and frame. Motion
  // that moves in the window moves the curves with it (shift-equivariant,
  // as DeepPhase's convolutions over time), which is what a phase needs to
  // turn with the motion. Excludes latent_time_queries; off by default
  // (docs/fidelity.md).
  bool latent_from_frames = false;
  // latent_from_frames only: the input frames are first resampled to the
  // latent axis's times by linear interpolation between the nearest frames
  // (frame_interpolation.h), so a sparse subset (keyframes) reaches every
  // latent sample as motion between them instead of as its nearest frame.
  // Off by default (docs/fidelity.md).
  bool frame_interpolation = false;
  // The decoder is equivariant to moving the latent along its axis: its
  // context is the N samples of the unbottlenecked latent as a set (per
  // sample, Linear(Lj -> dj) and Linear(Lr -> dr), no position code) instead
  // of one token per curve, and its queries carry no time code, only the
  // latent read at their time (needs latent_at_query_time). Then
  // decode(latent rolled by one sample, t + window_seconds/N) equals
  // decode(latent, t): static curves give the same pose at every time, so a
  // window's timing must be carried by curves that move, as in DeepPhase's
  // convolutional decoder. Excludes root_trend (a line in absolute time).
  bool equivariant_decoder = false;

  // Throws funphase::Error naming `source` and the offending key when a value
  // is out of range or the sizes are inconsistent.
  void validate(const std::string& source = "config") const;
  // Probes per time for heat codes (heat_probes, or its default).
  int64_t heat_probe_count() const;
};

void to_json(nlohmann::json& json, const FunPhaseConfig& config);
// Every size key is required; use_phase, encoder_depth, joint_code, heat_*,
// window_seconds are optional. Unknown keys are rejected (typos).
// Throws funphase::Error "<key>: <problem>".
void from_json(const nlohmann::json& json, FunPhaseConfig& config);

// Loads "tiny" / "small" / "paper" (or any <name>) from configs/<name>.json,
// looking in $FUNPHASE_CONFIG_DIR, then the source tree's configs/, then
// ./configs; a path ending in .json (or containing '/') is read directly.
// Throws funphase::Error naming the file and key on missing files, bad JSON,
// missing/unknown keys or invalid values.
FunPhaseConfig load_preset(const std::string& name_or_path);
// Writes `config` as pretty JSON, atomically.
void save_config(const std::string& path, const FunPhaseConfig& config);

// The per-joint code the config asks for, [J, joint_code_dim] float64:
// laplacian_encoding(adjacency, joint_code_dim) or the heat-diffusion code
// with heat_times / heat_probe_count() / heat_seed.
torch::Tensor joint_codes_for(const FunPhaseConfig& config, const torch::Tensor& adjacency);

}  // namespace funphase::nn
