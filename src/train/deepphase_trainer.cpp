// The PAE training loop: the step driver (train/step_driver.h) with the
// autoencoder's options, AdamW and warm-up + cosine schedule around
// DeepPhase's MSE objective.
#include <cmath>
#include <random>

#include <nlohmann/json.hpp>
#include <torch/torch.h>

#include "funphase/core/atomic_file.h"
#include "funphase/runtime/precision.h"
#include "funphase/core/error.h"
#include "funphase/core/text.h"
#include "funphase/data/batch.h"
#include "funphase/train/deepphase_run.h"
#include "funphase/train/schedule.h"
#include "funphase/train/step_driver.h"
#include "funphase/train/trainer.h"
#include "funphase/train/training_loop.h"

namespace funphase::train {
namespace fs = std::filesystem;
using nlohmann::json;


TrainResult train_deepphase(DeepPhaseRunConfig config, const data::MotionDataset& dataset, const fs::path& dir,
                            torch::Device device, bool resume, const Reporting& reporting) {
  const TrainOptions& opt = config.train;
  validate(opt);
  if (opt.dropout > 0) throw Error("DeepPhase training: the Periodic Autoencoder has no transformer blocks to drop");
  const auto& train_refs = training_windows(dataset);
  resolve_deepphase_config(config.model, dataset);
  const std::string mirroring = check_mirroring(opt, dataset);
  fs::create_directories(dir);
  torch::manual_seed(static_cast<uint64_t>(opt.seed));
  nn::DeepPhase model(config.model);
  model->to(device);
  torch::optim::AdamW optimizer(model->parameters(),
                                torch::optim::AdamWOptions(opt.lr).weight_decay(opt.weight_decay));
  DriverOptions driver = driver_options(opt, dir, "train", "training");
  driver.reporting = reporting;
  driver.model_config = config.model;
  if (resume) data::check_same_dataset(dir, dataset.meta(), data::describe_sources(config.sources));
  const int64_t first_step = open_run_state(driver, *model, optimizer, device, resume);
  const bool writer = writes_run_files(driver);
  if (writer) save_deepphase_run_config(dir, config);  // a resumed run keeps an extended step count
  if (!resume && writer) {
    data::save_dataset_meta(dir, dataset.meta());
    std::vector<SkeletonCodes> skeletons;  // the PAE has no joint codes: [J, 0]
    for (const auto& s : dataset.skeletons()) skeletons.push_back({s, torch::zeros({s.num_joints(), 0})});
    save_skeletons(dir, skeletons);
  }
  if (writer) reporting.say(format_text(
               "%s (DeepPhase PAE, %lld channels, window %lld frames at %g fps), %lld parameters, "
               "%zu train / %zu val windows, %s",
               config.model.preset.c_str(), static_cast<long long>(config.model.channels),
               static_cast<long long>(config.model.frames), config.model.fps,
               static_cast<long long>(model->parameter_count()), train_refs.size(),
               dataset.windows(data::Split::Val).size(),
               first_step > 0 ? ("resuming at step " + std::to_string(first_step)).c_str() : "from scratch"));
  if (writer && !mirroring.empty()) reporting.say(mirroring);

  const TrainingWindows windows(dataset, train_refs, data::source_weights(config.sources));
  const CosineSchedule schedule{opt.lr, opt.min_lr, opt.warmup_steps, opt.steps};
  DriverHooks hooks;
  hooks.learning_rate = [&](int64_t step) { return schedule.at(step); };
  BatchPrefetcher batches = training_batches(dataset, windows, opt, device);
  hooks.ahead = batches.ahead_hook();
  hooks.step = [&](int64_t, std::mt19937_64& rng) {
    auto batch = batches.take(rng);
    auto x = deepphase_batch_features(batch);
    nn::DeepPhaseOutput out;
    {
      AutocastScope autocast(parse_precision(opt.precision), device.type());  // bf16: the network only
      out = model->forward(x);
    }
    StepResult r{deepphase_loss(out.reconstruction.to(torch::kFloat32), x, batch.joint_mask)};
    r.terms = {{"mean_frequency_hz", out.params.frequency.detach().mean()},
               {"mean_amplitude", out.params.amplitude.detach().mean()}};
    return r;
  };
  TrainResult result = run_autoencoder_steps(
      driver, hooks, *model, optimizer, first_step, opt, dataset, dir,
      [&](const std::vector<data::WindowRef>& refs) { return evaluate_deepphase(model, dataset, refs, device); },
      json{{"kind", run_kind_name(RunKind::DeepPhase)}});
  result.prefetched_batches = batches.prefetched();
  return result;
}

}  // namespace funphase::train
