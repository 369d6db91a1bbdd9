// The PAE training loop: the FunPhase loop's machinery (per-step generators,
// AdamW, warm-up + cosine schedule, gradient clipping, log.jsonl, atomic
// checkpoints, exact resume) around DeepPhase's MSE objective.
#include <chrono>
#include <cmath>
#include <fstream>
#include <random>

#include <nlohmann/json.hpp>
#include <torch/torch.h>

#include "funphase/core/atomic_file.h"
#include "funphase/core/error.h"
#include "funphase/core/progress.h"
#include "funphase/data/batch.h"
#include "funphase/train/checkpoint.h"
#include "funphase/train/deepphase_run.h"
#include "funphase/train/schedule.h"
#include "funphase/train/training_loop.h"

namespace funphase::train {
namespace fs = std::filesystem;
using nlohmann::json;

namespace {
json metrics_json(const ReconstructionMetrics& m) {
  return json{{"loss", m.loss},
              {"position_error_cm", m.position_error_cm},
              {"rotation_error_rad", m.rotation_error_rad},
              {"root_error_cm", m.root_error_cm},
              {"windows", m.windows}};
}
}  // namespace

TrainResult train_deepphase(DeepPhaseRunConfig config, const data::MotionDataset& dataset, const fs::path& dir,
                            torch::Device device, bool resume) {
  const TrainOptions& opt = config.train;
  const auto& train_refs = dataset.windows(data::Split::Train);
  if (train_refs.empty()) {
    throw Error("no training windows: every train clip is shorter than " +
                std::to_string(dataset.options().window_frames) + " frames");
  }
  if (opt.batch_size < 1) throw Error("batch size must be >= 1");
  resolve_deepphase_config(config.model, dataset);
  fs::create_directories(dir);
  torch::manual_seed(static_cast<uint64_t>(opt.seed));
  nn::DeepPhase model(config.model);
  model->to(device);
  torch::optim::AdamW optimizer(model->parameters(),
                                torch::optim::AdamWOptions(opt.lr).weight_decay(opt.weight_decay));
  const fs::path checkpoint = dir / run_files::kCheckpoint;
  const fs::path log_path = dir / run_files::kLog;

  int64_t first_step = 0;
  if (resume) {
    first_step = load_checkpoint(checkpoint, *model, &optimizer, device);
    truncate_log(log_path, first_step);
    save_deepphase_run_config(dir, config);  // keeps an extended step count
  } else {
    save_deepphase_run_config(dir, config);
    data::save_dataset_meta(dir, dataset.meta());
    std::vector<SkeletonCodes> skeletons;  // the PAE has no joint codes: [J, 0]
    for (const auto& s : dataset.skeletons()) skeletons.push_back({s, torch::zeros({s.num_joints(), 0})});
    save_skeletons(dir, skeletons);
    write_text_atomically(log_path, "");
  }
  std::fprintf(stderr,
               "funphase train: %s (DeepPhase PAE, %lld channels, window %lld frames at %g fps), %lld parameters, "
               "%zu train / %zu val windows, %s\n",
               config.model.preset.c_str(), static_cast<long long>(config.model.channels),
               static_cast<long long>(config.model.frames), config.model.fps,
               static_cast<long long>(model->parameter_count()), train_refs.size(),
               dataset.windows(data::Split::Val).size(),
               first_step > 0 ? ("resuming at step " + std::to_string(first_step)).c_str() : "from scratch");

  const auto val_refs = spread(dataset.windows(data::Split::Val), opt.val_windows);
  CosineSchedule schedule{opt.lr, opt.min_lr, opt.warmup_steps, opt.steps};
  std::ofstream log(log_path, std::ios::app);
  Progress progress("train", first_step, opt.steps);
  TrainResult result;
  result.first_step = first_step;
  double busy_seconds = 0;
  double last_val = std::nan("");
  model->train();
  for (int64_t step = first_step; step < opt.steps; ++step) {
    auto t0 = std::chrono::steady_clock::now();
    auto rng = step_rng(opt.seed, step);
    std::uniform_int_distribution<size_t> pick(0, train_refs.size() - 1);
    std::vector<data::WindowRef> refs;
    for (int64_t b = 0; b < opt.batch_size; ++b) refs.push_back(train_refs[pick(rng)]);
    auto batch = data::make_batch(dataset, refs, device);
    auto x = deepphase_batch_features(batch);
    auto out = model->forward(x);
    auto loss_tensor = deepphase_loss(out.reconstruction, x, batch.joint_mask);

    const double lr = schedule.at(step);
    for (auto& group : optimizer.param_groups()) static_cast<torch::optim::AdamWOptions&>(group.options()).lr(lr);
    optimizer.zero_grad();
    loss_tensor.backward();
    if (opt.grad_clip > 0) torch::nn::utils::clip_grad_norm_(model->parameters(), opt.grad_clip);
    optimizer.step();
    const double loss = loss_tensor.item<double>();
    if (!std::isfinite(loss)) throw Error("training diverged at step " + std::to_string(step) + " (loss is not finite)");
    const double dt = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    busy_seconds += dt;
    ++result.steps_done;
    const int64_t done = step + 1;

    json line;
    if (opt.log_every > 0 && (done % opt.log_every == 0 || done == opt.steps)) {
      line = {{"step", done},
              {"loss", loss},
              {"mean_frequency_hz", out.params.frequency.mean().item<double>()},
              {"mean_amplitude", out.params.amplitude.mean().item<double>()},
              {"lr", lr},
              {"step_time_s", dt},
              {"windows_per_s", opt.batch_size / dt}};
    }
    if (!val_refs.empty() && ((opt.val_every > 0 && done % opt.val_every == 0) || done == opt.steps)) {
      auto val = evaluate_deepphase(model, dataset, val_refs, device);
      last_val = val.loss;
      if (line.is_null()) line = {{"step", done}};
      line["val_loss"] = val.loss;
      line["val_position_cm"] = val.position_error_cm;
      line["val_rotation_rad"] = val.rotation_error_rad;
      result.val = val;
    }
    if (!line.is_null()) {
      log << line.dump() << "\n";
      log.flush();
    }
    if ((opt.checkpoint_every > 0 && done % opt.checkpoint_every == 0) || done == opt.steps) {
      save_checkpoint(checkpoint, *model, &optimizer, done);
    }
    char extra[128];
    std::snprintf(extra, sizeof extra, "loss %.5f val %.5f lr %.2e", loss, last_val, lr);
    progress.update(step, extra);
  }
  progress.finish();
  if (result.steps_done > 0) result.windows_per_second = result.steps_done * opt.batch_size / busy_seconds;
  if (val_refs.empty() || result.steps_done == 0) result.val = evaluate_deepphase(model, dataset, val_refs, device);
  const auto test_refs = spread(dataset.windows(data::Split::Test), 4 * opt.val_windows);
  auto test = evaluate_deepphase(model, dataset, test_refs, device);
  write_text_atomically(dir / run_files::kMetrics,
                        json{{"model_kind", kDeepPhaseKind},
                             {"step", opt.steps},
                             {"val", metrics_json(result.val)},
                             {"test", metrics_json(test)},
                             {"train_windows_per_second", result.windows_per_second}}
                                .dump(2) + "\n");
  return result;
}

}  // namespace funphase::train
