// funphase train-classifier: the motion style classifier that eval-gen's FID
// and style accuracy read (CAMDM's design, include/funphase/eval/style_classifier.h).
#include <cstdio>
#include <filesystem>

#include "app_common.h"
#include "command.h"
#include "funphase/core/error.h"
#include "funphase/runtime/runtime.h"
#include "funphase/data/cache.h"
#include "funphase/eval/style_training.h"

namespace funphase::cli::cmd_train_classifier {
namespace {

struct TrainClassifierArgs {
  std::string data, out, format = "auto", label_pattern;
  int threads = 0;
  eval::StyleTrainOptions options;
};

int run(TrainClassifierArgs a) {
  if (a.threads > 0) configure_threads(a.threads);  // 0 keeps the global --threads
  eval::validate_style_train_options(a.options);
  if (std::filesystem::exists(std::filesystem::path(a.out) / "classifier.json")) {
    throw Error(a.out + ": already holds a trained classifier; choose another --out");
  }
  data::LoadOptions load;
  load.format = data::parse_format(a.format);
  load.label_pattern = a.label_pattern;
  if (!a.label_pattern.empty()) load.label_kind = a.options.label_kind;
  auto loaded = data::load_clips_cached(a.data, load);
  // stdout: stderr keeps to one line when the training refuses the data.
  std::printf("funphase train-classifier: %zu clips from %s%s\n", loaded.clips.size(), a.data.c_str(),
               loaded.from_cache ? " (cache)" : "");
  a.options.data_path = a.data;
  a.options.reporting = command_reporting("train-classifier");
  auto result = eval::train_style_classifier(loaded.clips, a.options, a.out);
  const auto& c = result.classifier;
  std::printf("trained %lld epochs on %lld windows of %lld clips (%zu classes, %lld frames at %g fps) in %.0f s\n",
              static_cast<long long>(c.epochs_done), static_cast<long long>(c.train_windows),
              static_cast<long long>(c.train_clips), c.classes.size(), static_cast<long long>(c.config.window_frames),
              c.options.fps, result.seconds);
  std::printf("train accuracy %.1f %%; held-out accuracy %.1f %% of %lld windows (%.1f %% of %lld clips)\n",
              100.0 * result.train_accuracy, 100.0 * c.heldout_accuracy, static_cast<long long>(c.heldout_windows),
              100.0 * c.heldout_clip_accuracy, static_cast<long long>(c.heldout_clips));
  std::printf("classifier folder: %s\n", a.out.c_str());
  return 0;
}

std::function<int()> setup(CLI::App& sub) {
  auto a = std::make_shared<TrainClassifierArgs>();
  auto& o = a->options;
  sub.add_option("--data", a->data, "labelled motion folder (or 'synthetic')")->required();
  sub.add_option("--out", a->out, "classifier folder to write")->required();
  sub.add_option("--epochs", o.epochs, "passes over the training windows (CAMDM: 50)")->capture_default_str()
      ->check(CLI::PositiveNumber);
  sub.add_option("--split-seed", o.split_seed, "seed of the held-out clips")->capture_default_str();
  sub.add_option("--heldout", o.heldout_fraction, "share of clips held out")->capture_default_str()
      ->check(CLI::Range(0.01, 0.99));
  sub.add_option("--seed", o.seed, "initialisation and batch order")->capture_default_str();
  sub.add_option("--label", o.label_kind, "clip label naming the class")->capture_default_str();
  sub.add_option("--fps", o.fps, "frame rate the clips are resampled to")->capture_default_str()
      ->check(CLI::PositiveNumber);
  sub.add_option("--window", o.window_frames, "window length in frames (CAMDM: 60 at 30 fps)")->capture_default_str()
      ->check(CLI::Range(int64_t{3}, int64_t{100000}));
  sub.add_option("--stride", o.stride, "frames between window starts")->capture_default_str()
      ->check(CLI::PositiveNumber);
  sub.add_option("--batch-size", o.batch_size, "windows per step")->capture_default_str()
      ->check(CLI::Range(int64_t{2}, int64_t{1} << 20));
  sub.add_option("--lr", o.lr, "Adam learning rate")->capture_default_str()->check(CLI::PositiveNumber);
  sub.add_option("--format", a->format, "auto, bandai, 100style, dog, generic, synthetic")->capture_default_str();
  sub.add_option("--label-pattern", a->label_pattern, "generic folders: regex with one capture group for the label");
  sub.add_option("--threads", a->threads, "CPU threads (0: the global --threads)")->capture_default_str();
  return [a] { return run(*a); };
}

}  // namespace

FUNPHASE_COMMAND("train-classifier", "Train the motion style classifier behind FID and style accuracy", 62, setup);

}  // namespace funphase::cli::cmd_train_classifier
