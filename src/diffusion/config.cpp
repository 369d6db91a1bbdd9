#include "funphase/diffusion/config.h"

#include <filesystem>
#include <fstream>
#include <set>

#include <nlohmann/json.hpp>

#include "funphase/core/atomic_file.h"
#include "funphase/core/error.h"
#include "funphase/core/preset_path.h"

namespace funphase::diffusion {
namespace fs = std::filesystem;
using nlohmann::json;

namespace {

void reject_unknown(const json& j, const std::set<std::string>& keys, const std::string& where) {
  if (!j.is_object()) throw Error(where + ": expected an object");
  for (const auto& [key, value] : j.items()) {
    if (!keys.count(key)) throw Error(where + "." + key + ": unknown key");
  }
}

template <typename T>
void read(const json& j, const char* key, T& out) {
  if (j.contains(key)) {
    try {
      out = j.at(key).get<T>();
    } catch (const json::exception& e) {
      throw Error(std::string(key) + ": " + e.what());
    }
  }
}

}  // namespace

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
  reject_unknown(j, {"preset", "dim", "blocks", "heads", "mlp_ratio", "time_dim", "class_dim", "context_dim",
                     "cond_dim", "tokens", "token_dim", "classes"},
                 "model");
  read(j, "preset", c.preset);
  read(j, "dim", c.dim);
  read(j, "blocks", c.blocks);
  read(j, "heads", c.heads);
  read(j, "mlp_ratio", c.mlp_ratio);
  read(j, "time_dim", c.time_dim);
  read(j, "class_dim", c.class_dim);
  read(j, "context_dim", c.context_dim);
  read(j, "cond_dim", c.cond_dim);
  read(j, "tokens", c.tokens);
  read(j, "token_dim", c.token_dim);
  read(j, "classes", c.classes);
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

void from_json(const json& j, DiffusionTrainOptions& o) {
  reject_unknown(j, {"steps", "batch_size", "lr", "weight_decay", "grad_clip", "warmup_steps", "ema_decay",
                     "class_drop", "context_drop", "min_snr_gamma", "timesteps", "beta_min", "beta_max",
                     "phase_transform", "label_kind", "checkpoint_every", "log_every", "seed"},
                 "train");
  read(j, "steps", o.steps);
  read(j, "batch_size", o.batch_size);
  read(j, "lr", o.lr);
  read(j, "weight_decay", o.weight_decay);
  read(j, "grad_clip", o.grad_clip);
  read(j, "warmup_steps", o.warmup_steps);
  read(j, "ema_decay", o.ema_decay);
  read(j, "class_drop", o.class_drop);
  read(j, "context_drop", o.context_drop);
  read(j, "min_snr_gamma", o.min_snr_gamma);
  read(j, "timesteps", o.timesteps);
  read(j, "beta_min", o.beta_min);
  read(j, "beta_max", o.beta_max);
  read(j, "phase_transform", o.phase_transform);
  read(j, "label_kind", o.label_kind);
  read(j, "checkpoint_every", o.checkpoint_every);
  read(j, "log_every", o.log_every);
  read(j, "seed", o.seed);
}

void to_json(json& j, const DiffusionConfig& c) { j = json{{"model", c.model}, {"train", c.train}}; }

void from_json(const json& j, DiffusionConfig& c) {
  reject_unknown(j, {"model", "train"}, "diffusion config");
  if (j.contains("model")) c.model = j.at("model").get<DiffusionModelConfig>();
  if (j.contains("train")) c.train = j.at("train").get<DiffusionTrainOptions>();
}

DiffusionConfig load_diffusion_preset(const std::string& name_or_path) {
  const fs::path path = find_preset_file(name_or_path, {"diffusion", "diffusion_"});
  json j;
  try {
    j = json::parse(read_file(path));
  } catch (const json::exception& e) {
    throw InputError(path.string(), 0, std::string("malformed JSON: ") + e.what());
  }
  DiffusionConfig config;
  try {
    config = j.get<DiffusionConfig>();
  } catch (const InputError&) {
    throw;
  } catch (const Error& e) {
    throw InputError(path.string(), 0, e.what());
  }
  if (config.model.preset.empty()) config.model.preset = path.stem().string();
  return config;
}

}  // namespace funphase::diffusion
