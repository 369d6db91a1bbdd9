// funphase train-controller: the neural motion controller (paper §5.3) on
// per-frame phase vectors of a trained FunPhase or DeepPhase run, or without
// phase (the ablation). docs/controller.md.
#include <cstdio>
#include <memory>
#include <optional>

#include "app_common.h"
#include "command.h"
#include "funphase/control/controller_run.h"
#include "funphase/core/error.h"
#include "funphase/core/progress.h"
#include "funphase/runtime/runtime.h"
#include "funphase/data/cache.h"
#include "funphase/data/resample.h"
#include "funphase/train/clip_codec.h"
#include "funphase/train/deepphase_run.h"
#include "funphase/train/run_folder.h"

namespace funphase::cli::cmd_train_controller {
namespace {

struct TrainControllerArgs {
  std::string ae, data, out, config = "small", phase, device = "cpu", cache_dir;
  bool resume = false, no_cache = false;
  int64_t steps = 0, batch_size = 0, checkpoint_every = 0;
  double lr = 0;
  uint64_t seed = 0;
};

// A new controller run's info: the preset with the options given over it,
// and the phase run it is trained on (phase source and data come later).
control::ControllerRunInfo new_run_info(const TrainControllerArgs& a, const CLI::App& sub) {
  namespace fs = std::filesystem;
  if (a.ae.empty()) throw Error("--ae is required (the FunPhase or DeepPhase run whose phases drive the controller)");
  control::ControllerRunInfo info;
  info.config = control::load_controller_preset(a.config);
  apply_shared_train_flags(a, sub, info.config.train);
  info.ae_run = fs::absolute(a.ae).lexically_normal().string();
  info.ae_fingerprint = train::run_fingerprint(info.ae_run);
  return info;
}

// --phase, or by default the phase run's own kind (`deep`: a DeepPhase run).
control::PhaseSource choose_phase_source(const std::string& phase, bool deep, const std::string& ae_run) {
  const auto source = phase.empty() ? (deep ? control::PhaseSource::DeepPhase : control::PhaseSource::FunPhase)
                                    : control::parse_phase_source(phase);
  if (source == control::PhaseSource::FunPhase && deep) {
    throw Error(ae_run + ": a DeepPhase run; use --phase deepphase (or none) with it");
  }
  if (source == control::PhaseSource::DeepPhase && !deep) {
    throw Error(ae_run + ": not a DeepPhase run; --phase deepphase needs one (train one with funphase train --model deepphase)");
  }
  return source;
}

// The phase run: what gives the frame rate, the data, the split and the phases.
// Exactly one of `funphase` and `deepphase` holds it.
struct PhaseRun {
  std::optional<train::TrainedModel> funphase;
  std::optional<train::TrainedDeepPhase> deepphase;
  std::vector<data::DataSource> sources;  // as the run records them

  const data::DatasetMeta& meta() const { return deepphase ? deepphase->meta : funphase->meta; }
};

PhaseRun load_phase_run(const std::string& ae_run, bool deep, c10::Device device) {
  PhaseRun run;
  if (deep) {
    run.deepphase.emplace(train::load_trained_deepphase(ae_run, device));
    run.sources = run.deepphase->config.sources;
  } else {
    run.funphase.emplace(train::load_trained_model(ae_run, device));
    run.sources = run.funphase->config.sources;
  }
  return run;
}

// The controller run's clips (info's data), split and resampled as the phase run's dataset (`meta`).
data::MotionDataset load_controller_dataset(const TrainControllerArgs& a, const control::ControllerRunInfo& info,
                                            const data::DatasetMeta& meta) {
  data::LoadOptions load;
  load.format = data::parse_format(info.data_format);
  load.label_pattern = info.label_pattern;
  data::CacheOptions cache;
  cache.dir = a.cache_dir;
  cache.enabled = !a.no_cache;
  auto loaded = data::load_clips_cached(info.data_path, load, cache);
  if (primary_process()) {
    std::fprintf(stderr, "funphase train-controller: %zu clips from %s%s\n", loaded.clips.size(),
                 info.data_path.c_str(), loaded.from_cache ? " (cache)" : "");
  }
  return data::MotionDataset(std::move(loaded.clips), meta.options, &meta);
}

// The training and validation clips of `dataset` at the phase run's rate,
// with their phase vectors; sets info's skeleton (and frame rate, on a new
// run) from the first, and skips the clips that do not match them.
std::vector<control::ControllerClip> controller_clips(const data::MotionDataset& dataset, PhaseRun& phase_run,
                                                      bool resume, control::ControllerRunInfo& info) {
  const bool deep = phase_run.deepphase.has_value();
  std::vector<control::ControllerClip> clips;
  int64_t skipped = 0;
  Progress progress("phases", 0, static_cast<int64_t>(dataset.clips().size()), primary_process() ? stderr : nullptr);
  for (size_t i = 0; i < dataset.clips().size(); ++i) {
    const auto split = dataset.split_of(static_cast<int64_t>(i));
    if (split == data::Split::Test) continue;  // held out for evaluation
    const auto& original = dataset.clips()[i];
    const double fps = deep ? phase_run.deepphase->fps() : train::model_fps(*phase_run.funphase, original);
    if (info.skeleton.names.empty()) info.skeleton = original.skeleton;
    if (!resume && info.fps == 0) info.fps = fps;
    if (!original.skeleton.same_topology(info.skeleton) || std::abs(fps - info.fps) > 1e-6) {
      ++skipped;
      continue;
    }
    control::ControllerClip c;
    c.clip = std::abs(original.fps - fps) > 1e-9 ? data::resample(original, fps) : original;
    c.validation = split == data::Split::Val;
    if (info.phase == control::PhaseSource::FunPhase) c.phase = train::phase_manifold(*phase_run.funphase, c.clip);
    if (info.phase == control::PhaseSource::DeepPhase) {
      c.phase = train::deepphase_phase_manifold(*phase_run.deepphase, c.clip);
    }
    if (c.phase.defined() && c.phase.size(0) != c.clip.num_frames()) {
      throw Error(c.clip.name + ": the phase run gave " + std::to_string(c.phase.size(0)) + " phase vectors for " +
                  std::to_string(c.clip.num_frames()) + " frames");
    }
    clips.push_back(std::move(c));
    progress.update(static_cast<int64_t>(i), clips.back().clip.name);
  }
  progress.finish();
  if (skipped > 0 && primary_process()) {
    std::fprintf(stderr, "funphase train-controller: skipped %lld clips of another skeleton or frame rate than %s\n",
                 static_cast<long long>(skipped), info.skeleton.names.front().c_str());
  }
  return clips;
}

int run(const TrainControllerArgs& a, const CLI::App& sub) {
  control::ControllerRunInfo info;
  train::RunFolder(a.out).check_open(train::RunKind::Controller, a.resume);
  if (a.resume) {
    info = control::load_controller_run_info(a.out);
    if (sub.count("--steps")) {  // a resumed run may be extended
      info.config.train.steps = extended_steps("train-controller", a.steps, info.config.train.steps);
    }
  } else {
    info = new_run_info(a, sub);
  }
  const auto device = training_device(a.device);
  const bool deep = train::RunFolder(info.ae_run).kind() == train::RunKind::DeepPhase;
  if (!a.resume) info.phase = choose_phase_source(a.phase, deep, info.ae_run);
  auto phase_run = load_phase_run(info.ae_run, deep, device);
  if (!a.resume) {
    const auto source = data::source_for(phase_run.sources, a.data, info.ae_run);
    info.data_path = source.path;
    info.data_format = source.format;
    info.label_pattern = source.label_pattern;
  }
  const auto dataset = load_controller_dataset(a, info, phase_run.meta());
  const auto clips = controller_clips(dataset, phase_run, a.resume, info);
  if (!a.resume) {
    auto it = dataset.label_values().find("style");
    info.styles = it == dataset.label_values().end() ? std::vector<std::string>{} : it->second;
  }
  auto result = control::train_controller(info, clips, a.out, a.resume, command_reporting("train-controller"));
  if (!primary_process()) return 0;
  std::printf("trained %lld controller steps (%lld parameters, %s phases); mean loss of the last steps %.4f, "
              "validation loss %.4f\n",
              static_cast<long long>(result.steps_done), static_cast<long long>(result.parameters),
              control::phase_source_name(info.phase), result.final_loss, result.val_loss);
  std::printf("controller run folder: %s\n", a.out.c_str());
  return 0;
}

std::function<int()> setup(CLI::App& sub) {
  auto a = std::make_shared<TrainControllerArgs>();
  sub.add_option("--ae", a->ae, "FunPhase or DeepPhase run folder whose phase manifold drives the controller");
  sub.add_option("--data", a->data, "motion folder, or 'synthetic' (default: the run's data)");
  sub.add_option("--out", a->out, "controller run folder to write")->required();
  sub.add_option("--config", a->config, "controller preset (tiny, small, paper) or a JSON file")->capture_default_str();
  sub.add_option("--phase", a->phase,
                 "funphase, deepphase or none (gating on joint velocities; the ablation); default: the run's kind");
  sub.add_flag("--resume", a->resume, "continue the run in --out from its last checkpoint");
  sub.add_option("--steps", a->steps, "optimizer steps (default: the preset's)");
  sub.add_option("--batch-size", a->batch_size, "frames per step (default: the preset's)");
  sub.add_option("--lr", a->lr, "AdamW peak learning rate (default: the preset's)");
  sub.add_option("--seed", a->seed, "seed for initialisation, batches and dropout (default: the preset's)");
  sub.add_option("--checkpoint-every", a->checkpoint_every, "steps between checkpoints (default: the preset's)");
  sub.add_option("--device", a->device, "device of the phase run (cpu, cuda, cuda:N, auto)")->capture_default_str();
  sub.add_option("--cache-dir", a->cache_dir, "where parsed datasets are cached");
  sub.add_flag("--no-cache", a->no_cache, "always parse the BVH files");
  return [a, &sub] { return run(*a, sub); };
}

}  // namespace

FUNPHASE_DATA_PARALLEL_COMMAND("train-controller", "Train the neural motion controller on a run's phase manifold", 60, setup);

}  // namespace funphase::cli::cmd_train_controller
