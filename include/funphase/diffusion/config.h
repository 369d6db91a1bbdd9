// The diffusion model and its training, as stored in
// configs/diffusion_<preset>.json and in a diffusion run's config.json.
// Every size a checkpoint depends on is in DiffusionModelConfig; the token
// width and the number of classes come from the autoencoder run and the
// dataset, so one preset serves FunPhase and Function AE runs alike.
#pragma once

#include <cstdint>
#include <string>

#include <nlohmann/json_fwd.hpp>

namespace funphase::diffusion {

struct DiffusionModelConfig {
  std::string preset;            // name it was loaded as ("small", or the file stem)
  int64_t dim = 256;             // d_embed: width of a channel token inside the transformer
  int64_t blocks = 8;            // DiT blocks with adaptive layer norm
  int64_t heads = 8;             // attention heads; dim must be a multiple
  double mlp_ratio = 4.0;        // MLP hidden width = mlp_ratio * dim
  int64_t time_dim = 256;        // timestep embedding (sinusoidal + MLP)
  int64_t class_dim = 64;        // class embedding
  int64_t context_dim = 256;     // partial-motion (keyframes / joints) embedding
  int64_t cond_dim = 256;        // conditioning vector c fed to every adaLN
  // Filled from the autoencoder run, not from the preset file:
  int64_t tokens = 0;            // C: channels of the autoencoder
  int64_t token_dim = 0;         // 4 (FunPhase parameters) or N = latent_length (Function AE)
  int64_t classes = 0;           // K styles; class index K is the null class (classifier-free guidance)

  // Throws funphase::Error "<source>: <key>: <problem>".
  void validate(const std::string& source = "config") const;
};

struct DiffusionTrainOptions {
  int64_t steps = 2000;
  int64_t batch_size = 64;           // paper: 64
  double lr = 1e-4;                  // AdamW (paper: 1e-4, betas 0.9 / 0.999)
  double weight_decay = 0.01;        // paper: 0.01
  double grad_clip = 0.5;            // max global gradient norm (paper: 0.5); <= 0: no clipping
  int64_t warmup_steps = 100;        // linear warm-up to lr, then constant (train::WarmupConstantSchedule:
                                     // the EMA weights are sampled, no cosine decay)
  double ema_decay = 0.999;          // EMA of the weights used for sampling (see ema.h for the warm-up)
  double class_drop = 0.1;           // share of samples trained with the null class (CFG)
  double context_drop = 0.4;         // share of samples trained without partial-motion conditioning
  double min_snr_gamma = 5.0;        // min-SNR-γ loss weighting (paper: 5)
  int64_t timesteps = 1000;          // T
  double beta_min = 1e-4;
  double beta_max = 0.02;
  bool phase_transform = true;       // Eq. 9 on FunPhase parameters; false = raw (s, a, f, b) (Table 6 ablation)
  std::string label_kind = "style";  // which clip label is the class
  int64_t checkpoint_every = 500;
  int64_t log_every = 10;
  uint64_t seed = 0;

  // Throws funphase::Error "diffusion training options: <key> ..." naming the
  // value when these cannot train (steps or batch < 1, a rate <= 0, a share
  // outside [0, 1], an EMA decay outside [0, 1), a bad noise schedule, a
  // negative cadence).
  void validate() const;
};

struct DiffusionConfig {
  DiffusionModelConfig model;
  DiffusionTrainOptions train;
};

void to_json(nlohmann::json& j, const DiffusionModelConfig& c);
void from_json(const nlohmann::json& j, DiffusionModelConfig& c);
void to_json(nlohmann::json& j, const DiffusionTrainOptions& o);
void from_json(const nlohmann::json& j, DiffusionTrainOptions& o);
void to_json(nlohmann::json& j, const DiffusionConfig& c);
// Unknown keys are rejected (typos); missing keys keep their defaults.
void from_json(const nlohmann::json& j, DiffusionConfig& c);

// Loads "diffusion_tiny" / "diffusion_small" / "diffusion_paper" (a bare
// "small" means "diffusion_small") from $FUNPHASE_CONFIG_DIR, the source
// tree's configs/ or ./configs; a path ending in .json is read directly.
// A preset file holds {"model": {...}, "train": {...}}. Throws
// funphase::Error naming the file and key.
DiffusionConfig load_diffusion_preset(const std::string& name_or_path);

}  // namespace funphase::diffusion
