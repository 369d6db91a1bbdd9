// Controller configuration: presets (configs/controller_*.json or a file),
// their JSON form, and the names of the phase sources. The training run
// that uses them is controller_run.cpp.
#include <filesystem>
#include <string>

#include <nlohmann/json.hpp>

#include "funphase/control/controller_run.h"
#include "funphase/core/atomic_file.h"
#include "funphase/core/error.h"
#include "funphase/core/preset_path.h"

namespace funphase::control {
namespace fs = std::filesystem;
using nlohmann::json;

void to_json(json& j, const ControllerTrainOptions& o) {
  j = json{{"steps", o.steps},       {"batch_size", o.batch_size}, {"lr", o.lr},
           {"min_lr", o.min_lr},     {"warmup_steps", o.warmup_steps}, {"weight_decay", o.weight_decay},
           {"grad_clip", o.grad_clip}, {"val_every", o.val_every},   {"val_frames", o.val_frames},
           {"checkpoint_every", o.checkpoint_every}, {"log_every", o.log_every}, {"seed", o.seed}};
}

void from_json(const json& j, ControllerTrainOptions& o) {
  for (const auto& [key, v] : j.items()) {
    if (key == "steps") o.steps = v.get<int64_t>();
    else if (key == "batch_size") o.batch_size = v.get<int64_t>();
    else if (key == "lr") o.lr = v.get<double>();
    else if (key == "min_lr") o.min_lr = v.get<double>();
    else if (key == "warmup_steps") o.warmup_steps = v.get<int64_t>();
    else if (key == "weight_decay") o.weight_decay = v.get<double>();
    else if (key == "grad_clip") o.grad_clip = v.get<double>();
    else if (key == "val_every") o.val_every = v.get<int64_t>();
    else if (key == "val_frames") o.val_frames = v.get<int64_t>();
    else if (key == "checkpoint_every") o.checkpoint_every = v.get<int64_t>();
    else if (key == "log_every") o.log_every = v.get<int64_t>();
    else if (key == "seed") o.seed = v.get<uint64_t>();
    else throw Error("train: unknown key '" + key + "'");
  }
}

void to_json(json& j, const ControllerConfig& c) {
  j = json{{"preset", c.preset}, {"net", c.net}, {"features", c.features}, {"train", c.train}};
}

void from_json(const json& j, ControllerConfig& c) {
  for (const auto& [key, v] : j.items()) {
    if (key == "preset") c.preset = v.get<std::string>();
    else if (key == "net") c.net = v.get<ControllerNetConfig>();
    else if (key == "features") c.features = v.get<FeatureConfig>();
    else if (key == "train") c.train = v.get<ControllerTrainOptions>();
    else throw Error("unknown key '" + key + "'");
  }
}

ControllerConfig load_controller_preset(const std::string& name) {
  if (is_preset_file_path(name) && !fs::is_regular_file(name)) {
    throw Error("controller config '" + name + "': no such file");
  }
  const fs::path path = find_preset_file(name, {"controller", "controller_"});
  ControllerConfig c;
  try {
    c = json::parse(read_file(path)).get<ControllerConfig>();
  } catch (const json::exception& e) {
    throw InputError(path.string(), 0, std::string("malformed controller config: ") + e.what());
  } catch (const InputError&) {
    throw;
  } catch (const Error& e) {
    throw InputError(path.string(), 0, e.what());
  }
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
