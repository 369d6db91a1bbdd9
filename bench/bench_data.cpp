// Loading the MANN dog folder (42 BVH files, 45 MiB) by parsing every file
// versus from a warm clip cache; prints both times and the speed-up.
//   build/bench/bench_data [--benchmark_out=...]
#include <benchmark/benchmark.h>

#include <chrono>
#include <cstdio>
#include <filesystem>

#include "funphase/data/cache.h"
#include "funphase/data/loaders.h"

namespace fs = std::filesystem;
using namespace funphase;

namespace {

fs::path dog_folder() {
  const char* env = std::getenv("FUNPHASE_SHARED_DATA");
  return fs::path(env ? env : FUNPHASE_SHARED_DATA) / "mann_dog";
}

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

BENCHMARK(BM_LoadDogParse)->Unit(benchmark::kMillisecond)->Iterations(2);
BENCHMARK(BM_LoadDogWarmCache)->Unit(benchmark::kMillisecond)->Iterations(5);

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
