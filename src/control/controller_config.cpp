// Controller configuration: presets (configs/controller_*.json or a file),
// their JSON form, and the names of the phase sources. The training run
// that uses them is controller_run.cpp.
#include <cmath>
#include <filesystem>
#include <string>
#include <utility>

#include <nlohmann/json.hpp>

#include "funphase/control/controller_run.h"
#include "funphase/core/atomic_file.h"
#include "funphase/core/error.h"
#include "funphase/core/json_reader.h"
#include "funphase/core/preset_path.h"
#include "funphase/core/text.h"

namespace funphase::control {
namespace fs = std::filesystem;
using nlohmann::json;

void to_json(json& j, const ControllerTrainOptions& o) {
  j = json{{"steps", o.steps},       {"batch_size", o.batch_size}, {"lr", o.lr},
           {"min_lr", o.min_lr},     {"warmup_steps", o.warmup_steps}, {"weight_decay", o.weight_decay},
           {"grad_clip", o.grad_clip}, {"val_every", o.val_every},   {"val_frames", o.val_frames},
           {"checkpoint_every", o.checkpoint_every}, {"log_every", o.log_every}, {"seed", o.seed}};
}

void ControllerTrainOptions::validate() const {
  auto refuse = [](const std::string& what, double value) {
    throw Error("controller training options: " + what + " (got " + format_text("%g", value) + ")");
  };
  if (steps < 1) refuse("steps must be >= 1", static_cast<double>(steps));
  if (batch_size < 1) refuse("batch_size must be >= 1", static_cast<double>(batch_size));
  if (!(lr > 0) || !std::isfinite(lr)) refuse("lr must be a positive number", lr);
  if (!(min_lr >= 0) || min_lr > lr) refuse("min_lr must be in [0, lr]", min_lr);
  if (warmup_steps < 0) refuse("warmup_steps must be >= 0", static_cast<double>(warmup_steps));
  if (!(weight_decay >= 0)) refuse("weight_decay must be >= 0", weight_decay);
  const std::pair<const char*, int64_t> counts[] = {{"val_every", val_every},
                                                    {"val_frames", val_frames},
                                                    {"checkpoint_every", checkpoint_every},
                                                    {"log_every", log_every}};
  for (const auto& [name, v] : counts) {
    if (v < 0) refuse(std::string(name) + " must be >= 0", static_cast<double>(v));
  }
}

void from_json(const json& j, ControllerTrainOptions& o) {
  JsonObjectReader r(j, "train");
  r.optional("steps", o.steps);
  r.optional("batch_size", o.batch_size);
  r.optional("lr", o.lr);
  r.optional("min_lr", o.min_lr);
  r.optional("warmup_steps", o.warmup_steps);
  r.optional("weight_decay", o.weight_decay);
  r.optional("grad_clip", o.grad_clip);
  r.optional("val_every", o.val_every);
  r.optional("val_frames", o.val_frames);
  r.optional("checkpoint_every", o.checkpoint_every);
  r.optional("log_every", o.log_every);
  r.optional("seed", o.seed);
  r.finish();
}

void to_json(json& j, const ControllerConfig& c) {
  j = json{{"preset", c.preset}, {"net", c.net}, {"features", c.features}, {"train", c.train}};
}

void from_json(const json& j, ControllerConfig& c) {
  JsonObjectReader r(j, "controller");
  r.optional("preset", c.preset);
  r.optional("net", c.net);
  r.optional("features", c.features);
  r.optional("train", c.train);
  r.finish();
}

ControllerConfig load_controller_preset(const std::string& name) {
  if (is_preset_file_path(name) && !fs::is_regular_file(name)) {
    throw Error("controller config '" + name + "': no such file");
  }
  const fs::path path = find_preset_file(name, {"controller", "controller_"});
  ControllerConfig c = read_naming_file(path.string(), "malformed controller config",
                                        [&] { return json::parse(read_file(path)).get<ControllerConfig>(); });
  if (c.preset.empty()) c.preset = path.stem().string();
  c.features.validate(path.string());
  return c;
}

const char* phase_source_name(PhaseSource s) {
  switch (s) {
    case PhaseSource::FunPhase: return "funphase";
    case PhaseSource::DeepPhase: return "deepphase";
    case PhaseSource::None: return "none";
  }
  return "";
}

PhaseSource parse_phase_source(const std::string& name) {
  if (name == "funphase") return PhaseSource::FunPhase;
  if (name == "deepphase") return PhaseSource::DeepPhase;
  if (name == "none") return PhaseSource::None;
  throw Error("unknown phase source '" + name + "': expected funphase, deepphase or none");
}

}  // namespace funphase::control
