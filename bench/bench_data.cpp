// Loading the MANN dog folder (42 BVH files, 45 MiB) by parsing every file
// versus from a warm clip cache; prints both times and the speed-up. Then
// what a training step spends building its batch of 16 one-second Bandai
// Namco windows, as recorded, mirrored, played at another speed, or both
// (the --mirror and --speed-augment recipes of docs/training.md), and 60
// training steps with that batch built in the step or on a second thread
// (--prefetch).
//   build/bench/bench_data [--benchmark_out=...]
#include <benchmark/benchmark.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <random>
#include <string>

#include "funphase/data/batch.h"
#include "funphase/data/cache.h"
#include "funphase/data/loaders.h"
#include "funphase/nn/deepphase.h"
#include "funphase/train/deepphase_run.h"
#include "funphase/train/trainer.h"

namespace fs = std::filesystem;
using namespace funphase;

namespace {

fs::path shared_folder(const char* name) {
  const char* env = std::getenv("FUNPHASE_SHARED_DATA");
  return fs::path(env ? env : FUNPHASE_SHARED_DATA) / name;
}

fs::path dog_folder() { return shared_folder("mann_dog"); }

fs::path bench_cache_dir() { return fs::temp_directory_path() / "funphase_bench_cache"; }

double parse_seconds = 0, cache_seconds = 0;

void BM_LoadDogParse(benchmark::State& state) {
  for (auto _ : state) {
    auto start = std::chrono::steady_clock::now();
    auto clips = data::load_clips(dog_folder());
    benchmark::DoNotOptimize(clips.data());
    parse_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    state.counters["clips"] = static_cast<double>(clips.size());
  }
}

void BM_LoadDogWarmCache(benchmark::State& state) {
  data::CacheOptions cache;
  cache.dir = bench_cache_dir();
  data::load_clips_cached(dog_folder(), {}, cache);  // warm it
  for (auto _ : state) {
    auto start = std::chrono::steady_clock::now();
    auto result = data::load_clips_cached(dog_folder(), {}, cache);
    if (!result.from_cache) state.SkipWithError(("cache not used: " + result.rebuild_reason).c_str());
    benchmark::DoNotOptimize(result.clips.data());
    cache_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  }
}

// Bandai Namco at 30 fps, 1-s windows from every frame: the fidelity runs'
// dataset (docs/fidelity.md), parsed once for every batch benchmark; null
// (and `why` says so) where the folder cannot be read.
const data::MotionDataset* bandai(std::string* why) {
  static std::string error;
  static const std::unique_ptr<data::MotionDataset> dataset = []() -> std::unique_ptr<data::MotionDataset> {
    data::DatasetOptions options;
    options.fps = 30;
    options.window_frames = 30;
    options.stride = 1;
    try {
      return std::make_unique<data::MotionDataset>(data::load_clips(shared_folder("bandai_namco")), options);
    } catch (const std::exception& e) {
      error = e.what();
      return nullptr;
    }
  }();
  *why = error;
  return dataset.get();
}

// bandai() for a benchmark on one thread; null, and the benchmark marked
// skipped with the reason, where the folder cannot be read.
const data::MotionDataset* bandai_on_one_thread(benchmark::State& state) {
  torch::set_num_threads(1);
  std::string why;
  const data::MotionDataset* dataset = bandai(&why);
  if (!dataset) state.SkipWithError(("no Bandai Namco data: " + why).c_str());
  return dataset;
}

// Args: percent of windows mirrored, speed augmentation in percent.
void BM_TrainingBatch(benchmark::State& state) {
  const data::MotionDataset* loaded = bandai_on_one_thread(state);
  if (!loaded) return;
  const data::MotionDataset& dataset = *loaded;
  const train::TrainingWindows windows(dataset, dataset.windows(data::Split::Train));
  train::TrainOptions opt;
  opt.batch_size = 16;
  opt.mirror_augment = static_cast<double>(state.range(0)) / 100;
  opt.speed_augment = static_cast<double>(state.range(1)) / 100;
  std::mt19937_64 rng(0);
  for (auto _ : state) {
    auto batch = data::make_batch(dataset, train::draw_training_windows(dataset, windows, opt, rng), torch::kCPU);
    benchmark::DoNotOptimize(batch.positions.data_ptr());
  }
}

// Args: model (0 small_frames, 1 deepphase_small), --prefetch (0 off, 1 on).
// 60 training steps of 16 Bandai Namco windows with --mirror 0.5
// --speed-augment 0.1, one thread, into a scratch run folder; "ms_per_step"
// is the driver's own step time (validation and checkpoints excluded), so
// the on / off ratio is what docs/performance.md measures with the CLI.
void BM_TrainStepsPrefetch(benchmark::State& state) {
  const data::MotionDataset* loaded = bandai_on_one_thread(state);
  if (!loaded) return;
  train::TrainOptions opt;
  opt.steps = 60;
  opt.batch_size = 16;
  opt.warmup_steps = 10;
  opt.val_every = 0;
  opt.val_windows = 8;
  opt.checkpoint_every = 1000;
  opt.log_every = 1000;
  opt.mirror_augment = 0.5;
  opt.speed_augment = 0.1;
  opt.prefetch = state.range(1) != 0;
  const fs::path dir = fs::temp_directory_path() / "funphase_bench_prefetch";
  train::Reporting quiet;
  quiet.quiet = true;
  double ms = 0;
  for (auto _ : state) {
    fs::remove_all(dir);
    train::TrainResult result;
    if (state.range(0) == 0) {
      train::RunConfig config;
      config.model = nn::load_preset("small_frames");
      config.train = opt;
      result = train::train_autoencoder(config, *loaded, dir, torch::kCPU, false, quiet);
    } else {
      train::DeepPhaseRunConfig config;
      config.model = nn::load_deepphase_preset("small");
      config.train = opt;
      result = train::train_deepphase(config, *loaded, dir, torch::kCPU, false, quiet);
    }
    ms = 1000.0 * static_cast<double>(opt.batch_size) / result.windows_per_second;
  }
  state.counters["ms_per_step"] = ms;
  fs::remove_all(dir);
}

BENCHMARK(BM_LoadDogParse)->Unit(benchmark::kMillisecond)->Iterations(2);
BENCHMARK(BM_LoadDogWarmCache)->Unit(benchmark::kMillisecond)->Iterations(5);
BENCHMARK(BM_TrainingBatch)
    ->ArgNames({"mirror%", "speed%"})
    ->Args({0, 0})
    ->Args({50, 0})
    ->Args({0, 10})
    ->Args({50, 10})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();
BENCHMARK(BM_TrainStepsPrefetch)
    ->ArgNames({"deepphase", "prefetch"})
    ->Args({0, 0})
    ->Args({0, 1})
    ->Args({1, 0})
    ->Args({1, 1})
    ->Iterations(1)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

}  // namespace

int main(int argc, char** argv) {
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  if (parse_seconds > 0 && cache_seconds > 0)
    std::printf("mann_dog load: parse %.3f s, warm cache %.3f s, speed-up %.1fx (last iteration of each)\n",
                parse_seconds, cache_seconds, parse_seconds / cache_seconds);
  fs::remove_all(bench_cache_dir());
  return 0;
}
