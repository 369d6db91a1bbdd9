// Using a trained diffusion run: sample phase-manifold latents with DDIM and
// decode them to motion with the frozen autoencoder. This is the API the
// `generate` and `eval-gen` commands share; it is stable.
//
// Usage:
//   auto run = diffusion::load_diffusion_run("runs/diff", torch::kCPU);
//   diffusion::GenerateRequest request;
//   request.style = "jog";  request.count = 8;  request.seconds = 2;
//   request.sampling.steps = 100;
//   for (auto& motion : diffusion::generate(run, request)) use(motion.clip);
//
// Motions longer than one window are generated window by window (windows
// overlapping by half, as train/clip_codec.h cuts clips): window k > 0 is
// conditioned on its overlap with the already generated motion (decoded,
// put in window k's canonical frame, encoded by the frozen encoder as a
// partial "prefix" view), and its canonical frame (facing yaw and ground
// position) is that of the decoded motion at its first frame; decode_clip
// then blends the windows with raised-cosine weights, so there are no seams.
// With keyframes or body completion every window is conditioned on the
// input's own window instead (its keyframes, or its kept joints) and placed
// in the input's canonical frame.
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include <torch/types.h>

#include "funphase/data/clip.h"
#include "funphase/diffusion/dit.h"
#include "funphase/diffusion/phase_transform.h"
#include "funphase/diffusion/schedule.h"
#include "funphase/diffusion/trainer.h"
#include "funphase/train/clip_codec.h"
#include "funphase/train/run.h"

namespace funphase::diffusion {

struct DiffusionRun {
  std::filesystem::path dir;
  DiffusionRunConfig config;
  train::TrainedModel ae;          // the frozen autoencoder the run was trained on
  LatentStats stats;
  DiffusionTransformer model{nullptr};  // the EMA weights (what sampling uses), eval mode
  NoiseSchedule schedule;
  torch::Device device{torch::kCPU};
  int64_t step = 0;                // training steps of the checkpoint

  const std::vector<std::string>& styles() const { return config.classes; }
  // "FunPhase Diffusion", "Function Diffusion" (Function AE latents) or
  // "FunPhase Diffusion (no phase transform)": the row a run stands for in
  // the paper's Tables 2 and 6.
  std::string variant() const;
  bool phase_transform() const { return config.diffusion.train.phase_transform; }
  double fps() const;              // the autoencoder's frame rate (windows are counted in it)
  int64_t window_frames() const;   // the autoencoder's window length at that rate
};

// Loads config, latent statistics, the EMA weights and the autoencoder run
// (config.ae_run). Throws funphase::Error naming the folder and the missing
// piece ("...: checkpoint not found", "...: not a diffusion run").
DiffusionRun load_diffusion_run(const std::filesystem::path& dir, torch::Device device = torch::kCPU);

// Index of `style` in run.styles(); throws funphase::Error
// "unknown style 'X' (known: a, b, c)".
int64_t style_index(const DiffusionRun& run, const std::string& style);

struct SamplingOptions {
  int64_t steps = 100;     // DDIM steps, 1..T (the paper uses 900 of 1000)
  double eta = 0.0;        // 0 = deterministic DDIM, 1 = DDPM-like
  double guidance = 1.0;   // classifier-free guidance scale on the class: v = v_∅ + w (v_y − v_∅); 1 = off
  uint64_t seed = 0;       // initial and fresh noise
};

// Standardised tokens [count, C, D] of `count` windows sampled with DDIM.
// `class_index` in 0..K (K = the null class: unconditional); `context`
// [count, C, D] standardised tokens of partial views (undefined = none).
torch::Tensor sample_tokens(DiffusionRun& run, int64_t count, int64_t class_index, const torch::Tensor& context,
                            const SamplingOptions& sampling);

// Standardised tokens [C, D] -> a window code (parameters for FunPhase runs,
// latent for Function AE runs) at `start_frame` in the canonical frame given.
train::WindowCode tokens_to_window(const DiffusionRun& run, const torch::Tensor& tokens, int64_t start_frame,
                                   double yaw = 0, double origin_x = 0, double origin_z = 0);

struct GenerateRequest {
  std::string style;          // class name; "" = unconditional (null class)
  // The autoencoder skeleton to generate on, by name (Skeleton::name); ""
  // = the run's first. In a skeleton-conditioned run (train.label_kind
  // "skeleton") it is the class as well, and `style` may name it instead.
  // Not with keyframes or completion (their input's skeleton is used).
  std::string skeleton;
  int64_t count = 1;          // motions
  double seconds = 0;         // length; 0 = one window. Ignored with keyframes / complete (the input's length)
  double fps = 0;             // output frame rate; 0 = the run's
  SamplingOptions sampling;   // motion i of the request uses noise from (seed, i)
  // Generation from sparse keyframes: the frames of `keyframes` (at the
  // run's rate) whose index is a multiple of keyframe_every (plus each
  // window's last frame) condition every window.
  const data::Clip* keyframes = nullptr;
  int64_t keyframe_every = 10;
  // Body completion: `joints` (indices into complete->skeleton) are
  // generated, every other joint and the root trajectory (unless joint 0 is
  // listed) are kept from `complete`, which conditions every window.
  const data::Clip* complete = nullptr;
  std::vector<int64_t> joints;
};

struct GeneratedMotion {
  data::Clip clip;            // on the run's training skeleton (or the input's), labels {"style": ...}
  train::ClipCode code;       // the sampled windows (parameters or latents), model frame rate
  torch::Tensor tokens;       // [windows, C, D] the raw sampled tokens, standardised
};

// Throws funphase::Error for an unknown style or skeleton, a skeleton and a
// different class in a skeleton-conditioned run, a keyframe / completion clip
// whose skeleton matches none of the autoencoder's, both inputs at once, or
// bad numbers (count < 1, steps outside 1..T, negative eta or seconds).
std::vector<GeneratedMotion> generate(DiffusionRun& run, const GenerateRequest& request);

}  // namespace funphase::diffusion
