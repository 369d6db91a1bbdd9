// funphase train: fit a FunPhase (or Function AE) autoencoder on a motion folder.
#include <cstdio>

#include "command.h"
#include "funphase/core/error.h"
#include "funphase/core/runtime.h"
#include "funphase/data/cache.h"
#include "funphase/train/trainer.h"

namespace funphase::cli {
namespace {

struct TrainArgs {
  std::string config = "small";
  std::string data;
  std::string out;
  bool resume = false;
  bool function_ae = false;
  std::string device = "cpu";
  std::string format = "auto";
  std::string label_pattern;
  std::string cache_dir;
  bool no_cache = false;
  train::TrainOptions train;
  data::DatasetOptions dataset;
};

int run_train(const TrainArgs& a, const CLI::App& sub) {
  train::RunConfig config;
  if (a.resume) {
    config = train::load_run_config(a.out);
    if (sub.count("--steps")) config.train.steps = a.train.steps;  // a resumed run may be extended
  } else {
    if (std::filesystem::exists(std::filesystem::path(a.out) / train::run_files::kCheckpoint)) {
      throw Error(a.out + ": already holds a trained run; pass --resume to continue it, or choose another --out");
    }
    if (a.data.empty()) throw Error("--data is required (a folder of BVH files, or 'synthetic')");
    config.model = nn::load_preset(a.config);
    if (a.function_ae) config.model.use_phase = false;
    config.train = a.train;
    config.data_path = a.data;
    config.data_format = a.format;
    config.label_pattern = a.label_pattern;
    config.dataset = a.dataset;
    if (config.dataset.window_frames <= 0) {
      throw Error("--window must be at least 2 frames");
    }
  }
  auto device = parse_device(a.device);
  data::LoadOptions load;
  load.format = data::parse_format(config.data_format);
  load.label_pattern = config.label_pattern;
  data::CacheOptions cache;
  cache.dir = a.cache_dir;
  cache.enabled = !a.no_cache;
  auto loaded = data::load_clips_cached(config.data_path, load, cache);
  std::fprintf(stderr, "funphase train: %zu clips from %s%s\n", loaded.clips.size(), config.data_path.c_str(),
               loaded.from_cache ? " (cache)" : "");
  data::MotionDataset dataset(std::move(loaded.clips), config.dataset);
  auto result = train::train_autoencoder(config, dataset, a.out, device, a.resume);
  std::printf("trained %lld steps (%.1f windows/s); validation: position %.2f cm, rotation %.4f rad\n",
              static_cast<long long>(result.steps_done), result.windows_per_second, result.val.position_error_cm,
              result.val.rotation_error_rad);
  std::printf("run folder: %s\n", a.out.c_str());
  return 0;
}

std::function<int()> setup(CLI::App& sub) {
  auto a = std::make_shared<TrainArgs>();
  sub.add_option("--config", a->config, "model preset (tiny, small, paper) or a JSON file")->capture_default_str();
  sub.add_option("--data", a->data, "folder (or file) of BVH motion, or 'synthetic'");
  sub.add_option("--out", a->out, "run folder to write")->required();
  sub.add_flag("--resume", a->resume, "continue the run in --out from its last checkpoint");
  sub.add_flag("--function-ae", a->function_ae, "train the Function AE ablation (no phase layer)");
  sub.add_option("--device", a->device, "cpu, cuda, cuda:N or auto")->capture_default_str();
  sub.add_option("--format", a->format, "auto, bandai, 100style, dog, generic, synthetic")->capture_default_str();
  sub.add_option("--label-pattern", a->label_pattern, "generic folders: regex with one capture group for the label");
  sub.add_option("--cache-dir", a->cache_dir, "where parsed datasets are cached");
  sub.add_flag("--no-cache", a->no_cache, "always parse the BVH files");
  sub.add_option("--steps", a->train.steps, "optimizer steps")->capture_default_str();
  sub.add_option("--batch-size", a->train.batch_size, "windows per step")->capture_default_str();
  sub.add_option("--lr", a->train.lr, "AdamW peak learning rate")->capture_default_str();
  sub.add_option("--warmup", a->train.warmup_steps, "warm-up steps")->capture_default_str();
  sub.add_option("--seed", a->train.seed, "seed for initialisation and sampling")->capture_default_str();
  sub.add_option("--val-every", a->train.val_every, "steps between validations")->capture_default_str();
  sub.add_option("--checkpoint-every", a->train.checkpoint_every, "steps between checkpoints")->capture_default_str();
  sub.add_option("--query-times", a->train.query_time_fraction, "share of frames decoded per step")->capture_default_str();
  sub.add_option("--query-joints", a->train.query_joint_fraction, "share of joints decoded per step")->capture_default_str();
  sub.add_option("--fps", a->dataset.fps, "resample clips to this rate (0 keeps each clip's)")->capture_default_str();
  sub.add_option("--window", a->dataset.window_frames, "frames per window")->capture_default_str();
  sub.add_option("--stride", a->dataset.stride, "frames between window starts")->capture_default_str();
  sub.add_option("--split-seed", a->dataset.seed, "seed of the train/val/test split")->capture_default_str();
  return [a, &sub] { return run_train(*a, sub); };
}

}  // namespace

FUNPHASE_COMMAND("train", "Train a FunPhase autoencoder (or the Function AE ablation)", 30, setup);

}  // namespace funphase::cli
