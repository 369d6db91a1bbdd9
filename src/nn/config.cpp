#include "funphase/nn/config.h"

#include <cmath>
#include <filesystem>

#include <nlohmann/json.hpp>

#include "funphase/core/atomic_file.h"
#include "funphase/core/error.h"
#include "funphase/core/json_reader.h"
#include "funphase/core/preset_path.h"
#include "funphase/nn/graph_encoding.h"

namespace funphase::nn {
namespace {

namespace fs = std::filesystem;

}  // namespace

int64_t FunPhaseConfig::heat_probe_count() const {
  if (heat_probes > 0) return heat_probes;
  if (heat_times.empty()) return 0;
  return joint_code_dim / static_cast<int64_t>(heat_times.size());
}

void FunPhaseConfig::validate(const std::string& source) const {
  auto positive = [&](int64_t value, const char* key) { require_value(value >= 1, source, key, "must be >= 1"); };
  positive(channels, "channels");
  positive(latent_length, "latent_length");
  require_value(latent_length >= 4, source, "latent_length", "must be >= 4 for a meaningful spectrum");
  positive(joint_latents, "joint_latents");
  positive(joint_dim, "joint_dim");
  positive(joint_encoder_blocks, "joint_encoder_blocks");
  positive(joint_decoder_blocks, "joint_decoder_blocks");
  positive(root_latents, "root_latents");
  positive(root_dim, "root_dim");
  positive(root_encoder_blocks, "root_encoder_blocks");
  positive(root_decoder_blocks, "root_decoder_blocks");
  require_value(encoder_depth >= 0, source, "encoder_depth", "must be >= 0");
  positive(heads, "heads");
  require_value(joint_dim % heads == 0, source, "heads", "must divide joint_dim");
  require_value(root_dim % heads == 0, source, "heads", "must divide root_dim");
  require_value(mlp_ratio > 0 && std::isfinite(mlp_ratio), source, "mlp_ratio", "must be > 0");
  require_value(bottleneck_kernel >= 1 && bottleneck_kernel <= latent_length, source, "bottleneck_kernel",
          "must be in [1, latent_length]");
  positive(time_frequencies, "time_frequencies");
  require_value(time_min_freq > 0 && std::isfinite(time_min_freq), source, "time_min_freq", "must be > 0 (Hz)");
  require_value(time_max_freq >= time_min_freq && std::isfinite(time_max_freq), source, "time_max_freq",
          "must be >= time_min_freq (Hz)");
  positive(joint_code_dim, "joint_code_dim");
  require_value(joint_code == "laplacian" || joint_code == "heat", source, "joint_code",
          "must be \"laplacian\" or \"heat\", got \"" + joint_code + "\"");
  if (joint_code == "heat") {
    require_value(!heat_times.empty(), source, "heat_times", "must not be empty");
    for (double t : heat_times) require_value(t >= 0 && std::isfinite(t), source, "heat_times", "must be >= 0");
    require_value(heat_probe_count() >= 1 &&
                heat_probe_count() * static_cast<int64_t>(heat_times.size()) == joint_code_dim,
            source, "heat_probes", "heat_times.size() * heat_probes must equal joint_code_dim");
  }
  require_value(window_seconds > 0 && std::isfinite(window_seconds), source, "window_seconds", "must be > 0");
  require_value(!(latent_from_frames && latent_time_queries), source, "latent_from_frames",
                "excludes latent_time_queries (both say where the latent curves come from)");
  require_value(!frame_interpolation || latent_from_frames, source, "frame_interpolation",
                "needs latent_from_frames (it resamples the frames that reader reads)");
  require_value(!equivariant_decoder || latent_at_query_time, source, "equivariant_decoder",
                "needs latent_at_query_time (its queries read the latent at their time)");
  require_value(!(equivariant_decoder && root_trend), source, "equivariant_decoder",
                "excludes root_trend (a line in absolute time)");
}

void to_json(nlohmann::json& json, const FunPhaseConfig& c) {
  json = nlohmann::json{{"preset", c.preset},
                        {"use_phase", c.use_phase},
                        {"channels", c.channels},
                        {"latent_length", c.latent_length},
                        {"joint_latents", c.joint_latents},
                        {"joint_dim", c.joint_dim},
                        {"joint_encoder_blocks", c.joint_encoder_blocks},
                        {"joint_decoder_blocks", c.joint_decoder_blocks},
                        {"root_latents", c.root_latents},
                        {"root_dim", c.root_dim},
                        {"root_encoder_blocks", c.root_encoder_blocks},
                        {"root_decoder_blocks", c.root_decoder_blocks},
                        {"encoder_depth", c.encoder_depth},
                        {"heads", c.heads},
                        {"mlp_ratio", c.mlp_ratio},
                        {"bottleneck_kernel", c.bottleneck_kernel},
                        {"time_frequencies", c.time_frequencies},
                        {"time_min_freq", c.time_min_freq},
                        {"time_max_freq", c.time_max_freq},
                        {"joint_code_dim", c.joint_code_dim},
                        {"joint_code", c.joint_code},
                        {"heat_times", c.heat_times},
                        {"heat_probes", c.heat_probes},
                        {"heat_seed", c.heat_seed},
                        {"window_seconds", c.window_seconds},
                        {"latent_at_query_time", c.latent_at_query_time},
                        {"root_trend", c.root_trend},
                        {"root_velocity_input", c.root_velocity_input}};
  // Written only when on, so the configs (and checkpoints) of runs made
  // before the option existed compare equal to what they read back as.
  if (c.latent_time_queries) json["latent_time_queries"] = true;
  if (c.latent_from_frames) json["latent_from_frames"] = true;
  if (c.frame_interpolation) json["frame_interpolation"] = true;
  if (c.equivariant_decoder) json["equivariant_decoder"] = true;
}

void from_json(const nlohmann::json& json, FunPhaseConfig& c) {
  FunPhaseConfig out;
  JsonObjectReader r(json, "model");
  r.optional("preset", out.preset);
  r.optional("use_phase", out.use_phase);
  r.required("channels", out.channels);
  r.required("latent_length", out.latent_length);
  r.required("joint_latents", out.joint_latents);
  r.required("joint_dim", out.joint_dim);
  r.required("joint_encoder_blocks", out.joint_encoder_blocks);
  r.required("joint_decoder_blocks", out.joint_decoder_blocks);
  r.required("root_latents", out.root_latents);
  r.required("root_dim", out.root_dim);
  r.required("root_encoder_blocks", out.root_encoder_blocks);
  r.required("root_decoder_blocks", out.root_decoder_blocks);
  r.optional("encoder_depth", out.encoder_depth);
  r.required("heads", out.heads);
  r.required("mlp_ratio", out.mlp_ratio);
  r.required("bottleneck_kernel", out.bottleneck_kernel);
  r.required("time_frequencies", out.time_frequencies);
  r.required("time_min_freq", out.time_min_freq);
  r.required("time_max_freq", out.time_max_freq);
  r.required("joint_code_dim", out.joint_code_dim);
  r.optional("joint_code", out.joint_code);
  r.optional("heat_times", out.heat_times);
  r.optional("heat_probes", out.heat_probes);
  r.optional("heat_seed", out.heat_seed);
  r.optional("window_seconds", out.window_seconds);
  r.optional("latent_at_query_time", out.latent_at_query_time);
  r.optional("root_trend", out.root_trend);
  r.optional("root_velocity_input", out.root_velocity_input);
  r.optional("latent_time_queries", out.latent_time_queries);
  r.optional("latent_from_frames", out.latent_from_frames);
  r.optional("frame_interpolation", out.frame_interpolation);
  r.optional("equivariant_decoder", out.equivariant_decoder);
  r.finish();
  c = out;
}

FunPhaseConfig load_preset(const std::string& name_or_path) {
  const fs::path path = find_preset_file(name_or_path);
  const std::string text = read_file(path);
  nlohmann::json json;
  try {
    json = nlohmann::json::parse(text);
  } catch (const nlohmann::json::parse_error& e) {
    throw InputError(path.string(), 0, std::string("invalid JSON: ") + e.what());
  }
  // A DeepPhase preset would fail on its first missing key; say what was meant.
  if (json.is_object() && json.contains("preset") && json["preset"].is_string() &&
      json["preset"].get<std::string>().rfind("deepphase", 0) == 0)
    throw InputError(path.string(), 0, "a DeepPhase preset: train it with --model deepphase");
  FunPhaseConfig config =
      read_naming_file(path.string(), "bad FunPhase config", [&] { return json.get<FunPhaseConfig>(); });
  if (config.preset.empty()) config.preset = path.stem().string();
  config.validate(path.string());
  return config;
}

void save_config(const std::string& path, const FunPhaseConfig& config) {
  nlohmann::json json = config;
  write_text_atomically(path, json.dump(2) + "\n");
}

torch::Tensor joint_codes_for(const FunPhaseConfig& config, const torch::Tensor& adjacency) {
  if (config.joint_code == "heat") {
    return heat_diffusion_encoding(adjacency, config.heat_times, config.heat_probe_count(), config.heat_seed);
  }
  return laplacian_encoding(adjacency, config.joint_code_dim);
}

}  // namespace funphase::nn
