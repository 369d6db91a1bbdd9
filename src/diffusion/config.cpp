#include "funphase/diffusion/config.h"

#include <filesystem>
#include <fstream>

#include <nlohmann/json.hpp>

#include "funphase/core/atomic_file.h"
#include "funphase/core/error.h"
#include "funphase/core/json_reader.h"
#include "funphase/core/preset_path.h"
#include "funphase/core/text.h"

namespace funphase::diffusion {
namespace fs = std::filesystem;
using nlohmann::json;


void DiffusionModelConfig::validate(const std::string& source) const {
  auto need = [&](bool ok, const char* key, const char* problem) {
    if (!ok) throw Error(source + ": " + key + ": " + problem);
  };
  need(dim >= 2 && dim % 2 == 0, "dim", "must be an even number >= 2");
  need(blocks >= 1, "blocks", "must be >= 1");
  need(heads >= 1 && dim % heads == 0, "heads", "must be >= 1 and divide dim");
  need(mlp_ratio > 0, "mlp_ratio", "must be > 0");
  need(time_dim >= 2 && time_dim % 2 == 0, "time_dim", "must be an even number >= 2");
  need(class_dim >= 1, "class_dim", "must be >= 1");
  need(context_dim >= 1, "context_dim", "must be >= 1");
  need(cond_dim >= 1, "cond_dim", "must be >= 1");
  need(tokens >= 1, "tokens", "must be >= 1 (the autoencoder's channels)");
  need(token_dim >= 1, "token_dim", "must be >= 1");
  need(classes >= 0, "classes", "must be >= 0");
}

void to_json(json& j, const DiffusionModelConfig& c) {
  j = json{{"preset", c.preset},       {"dim", c.dim},           {"blocks", c.blocks},
           {"heads", c.heads},         {"mlp_ratio", c.mlp_ratio}, {"time_dim", c.time_dim},
           {"class_dim", c.class_dim}, {"context_dim", c.context_dim}, {"cond_dim", c.cond_dim},
           {"tokens", c.tokens},       {"token_dim", c.token_dim}, {"classes", c.classes}};
}

void from_json(const json& j, DiffusionModelConfig& c) {
  JsonObjectReader r(j, "model");
  r.optional("preset", c.preset);
  r.optional("dim", c.dim);
  r.optional("blocks", c.blocks);
  r.optional("heads", c.heads);
  r.optional("mlp_ratio", c.mlp_ratio);
  r.optional("time_dim", c.time_dim);
  r.optional("class_dim", c.class_dim);
  r.optional("context_dim", c.context_dim);
  r.optional("cond_dim", c.cond_dim);
  r.optional("tokens", c.tokens);
  r.optional("token_dim", c.token_dim);
  r.optional("classes", c.classes);
  r.finish();
}

void to_json(json& j, const DiffusionTrainOptions& o) {
  j = json{{"steps", o.steps},
           {"batch_size", o.batch_size},
           {"lr", o.lr},
           {"weight_decay", o.weight_decay},
           {"grad_clip", o.grad_clip},
           {"warmup_steps", o.warmup_steps},
           {"ema_decay", o.ema_decay},
           {"class_drop", o.class_drop},
           {"context_drop", o.context_drop},
           {"min_snr_gamma", o.min_snr_gamma},
           {"timesteps", o.timesteps},
           {"beta_min", o.beta_min},
           {"beta_max", o.beta_max},
           {"phase_transform", o.phase_transform},
           {"label_kind", o.label_kind},
           {"checkpoint_every", o.checkpoint_every},
           {"log_every", o.log_every},
           {"seed", o.seed}};
}

void DiffusionTrainOptions::validate() const {
  auto refuse = [](const std::string& what, double value) {
    throw Error("diffusion training options: " + what + " (got " + format_text("%g", value) + ")");
  };
  if (steps < 1) refuse("steps must be >= 1", static_cast<double>(steps));
  if (batch_size < 1) refuse("batch_size must be >= 1", static_cast<double>(batch_size));
  if (!(lr > 0) || !std::isfinite(lr)) refuse("lr must be a positive number", lr);
  if (!(weight_decay >= 0)) refuse("weight_decay must be >= 0", weight_decay);
  if (warmup_steps < 0) refuse("warmup_steps must be >= 0", static_cast<double>(warmup_steps));
  if (!(ema_decay >= 0 && ema_decay < 1)) refuse("ema_decay must be in [0, 1)", ema_decay);
  if (!(class_drop >= 0 && class_drop <= 1)) refuse("class_drop must be in [0, 1]", class_drop);
  if (!(context_drop >= 0 && context_drop <= 1)) refuse("context_drop must be in [0, 1]", context_drop);
  if (!(min_snr_gamma > 0)) refuse("min_snr_gamma must be > 0", min_snr_gamma);
  if (timesteps < 1) refuse("timesteps must be >= 1", static_cast<double>(timesteps));
  if (!(beta_min > 0 && beta_min <= beta_max && beta_max < 1)) {
    throw Error("diffusion training options: beta_min and beta_max must satisfy 0 < beta_min <= beta_max < 1 (got " +
                format_text("%g and %g", beta_min, beta_max) + ")");
  }
  if (checkpoint_every < 0) refuse("checkpoint_every must be >= 0", static_cast<double>(checkpoint_every));
  if (log_every < 0) refuse("log_every must be >= 0", static_cast<double>(log_every));
}

void from_json(const json& j, DiffusionTrainOptions& o) {
  JsonObjectReader r(j, "train");
  r.optional("steps", o.steps);
  r.optional("batch_size", o.batch_size);
  r.optional("lr", o.lr);
  r.optional("weight_decay", o.weight_decay);
  r.optional("grad_clip", o.grad_clip);
  r.optional("warmup_steps", o.warmup_steps);
  r.optional("ema_decay", o.ema_decay);
  r.optional("class_drop", o.class_drop);
  r.optional("context_drop", o.context_drop);
  r.optional("min_snr_gamma", o.min_snr_gamma);
  r.optional("timesteps", o.timesteps);
  r.optional("beta_min", o.beta_min);
  r.optional("beta_max", o.beta_max);
  r.optional("phase_transform", o.phase_transform);
  r.optional("label_kind", o.label_kind);
  r.optional("checkpoint_every", o.checkpoint_every);
  r.optional("log_every", o.log_every);
  r.optional("seed", o.seed);
  r.finish();
}

void to_json(json& j, const DiffusionConfig& c) { j = json{{"model", c.model}, {"train", c.train}}; }

void from_json(const json& j, DiffusionConfig& c) {
  JsonObjectReader r(j, "diffusion config");
  r.optional("model", c.model);
  r.optional("train", c.train);
  r.finish();
}

DiffusionConfig load_diffusion_preset(const std::string& name_or_path) {
  const fs::path path = find_preset_file(name_or_path, {"diffusion", "diffusion_"});
  json j;
  try {
    j = json::parse(read_file(path));
  } catch (const json::exception& e) {
    throw InputError(path.string(), 0, std::string("malformed JSON: ") + e.what());
  }
  DiffusionConfig config =
      read_naming_file(path.string(), "bad diffusion config", [&] { return j.get<DiffusionConfig>(); });
  if (config.model.preset.empty()) config.model.preset = path.stem().string();
  return config;
}

}  // namespace funphase::diffusion
