// Shared by the train tests: a small synthetic dataset, the tiny presets'
// run configs for it and log.jsonl read back, so each test runs in seconds.
#pragma once

#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "funphase/data/dataset.h"
#include "funphase/data/synthetic.h"
#include "funphase/nn/config.h"
#include "funphase/nn/deepphase.h"
#include "funphase/train/deepphase_run.h"
#include "funphase/train/run.h"

namespace funphase::train::testing {

// Two clips per synthetic style, 3 s at 30 fps, 30-frame windows every 15.
inline data::MotionDataset small_dataset() {
  data::SyntheticOptions s;
  s.clips_per_style = 2;
  s.seconds = 3.0;
  s.fps = 30.0;
  data::DatasetOptions d;
  d.window_frames = 30;
  d.stride = 15;
  return data::MotionDataset(data::synthetic_dataset(s), d);
}

// The tiny recipe for any run config with `train`, `sources` and `dataset`
// (RunConfig, DeepPhaseRunConfig): `steps` steps of 8 windows, a checkpoint
// every 5 steps, a log line every step, the synthetic set in 30-frame windows.
template <class Config>
Config with_tiny_recipe(Config c, int64_t steps) {
  c.train.steps = steps;
  c.train.batch_size = 8;
  c.train.lr = 3e-3;
  c.train.warmup_steps = 5;
  c.train.val_every = 0;
  c.train.val_windows = 8;
  c.train.checkpoint_every = 5;
  c.train.log_every = 1;
  c.sources = data::resolve_sources(data::sources_from_arguments({"synthetic"}, "auto", ""));
  c.dataset.window_frames = 30;
  c.dataset.stride = 15;
  return c;
}

// The tiny FunPhase preset with the tiny recipe.
inline RunConfig tiny_config(int64_t steps) {
  RunConfig c;
  c.model = nn::load_preset("tiny");
  return with_tiny_recipe(c, steps);
}

// The tiny DeepPhase (PAE) preset with the tiny recipe.
inline DeepPhaseRunConfig tiny_deepphase_config(int64_t steps) {
  DeepPhaseRunConfig c;
  c.model = nn::load_deepphase_preset("tiny");
  return with_tiny_recipe(c, steps);
}

// log.jsonl, one object per line.
inline std::vector<nlohmann::json> read_log(const std::filesystem::path& file) {
  std::ifstream in(file);
  std::vector<nlohmann::json> lines;
  std::string line;
  while (std::getline(in, line)) lines.push_back(nlohmann::json::parse(line));
  return lines;
}

}  // namespace funphase::train::testing
