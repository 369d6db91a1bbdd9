// BVH throughput over every file of the shared motion data: parse (bytes of
// BVH text read per second) and format (bytes of BVH text written per second).
#include <benchmark/benchmark.h>

#include <algorithm>
#include <filesystem>
#include <string>
#include <vector>

#include "funphase/core/atomic_file.h"
#include "funphase/io/bvh.h"

namespace fs = std::filesystem;

namespace {
fs::path shared_data() {
  if (const char* env = std::getenv("FUNPHASE_SHARED_DATA")) return env;
  return FUNPHASE_SHARED_DATA;
}

struct Corpus {
  std::vector<std::string> names;
  std::vector<std::string> texts;
  int64_t bytes = 0;
};

// Loaded once; file reading is not part of the measurement.
const Corpus& corpus() {
  static const Corpus loaded = [] {
    Corpus c;
    if (!fs::is_directory(shared_data())) return c;
    std::vector<fs::path> paths;
    for (const auto& e : fs::recursive_directory_iterator(shared_data())) {
      if (e.is_regular_file() && e.path().extension() == ".bvh") paths.push_back(e.path());
    }
    std::sort(paths.begin(), paths.end());
    for (const fs::path& p : paths) {
      c.names.push_back(p.string());
      c.texts.push_back(funphase::read_file(p));
      c.bytes += static_cast<int64_t>(c.texts.back().size());
    }
    return c;
  }();
  return loaded;
}

void BM_ParseAllSharedBvh(benchmark::State& state) {
  const Corpus& c = corpus();
  if (c.texts.empty()) {
    state.SkipWithError("no shared data");
    return;
  }
  for (auto _ : state) {
    for (size_t i = 0; i < c.texts.size(); ++i) {
      funphase::io::Bvh bvh = funphase::io::parse_bvh(c.texts[i], c.names[i]);
      benchmark::DoNotOptimize(bvh.values.data());
    }
  }
  state.SetBytesProcessed(state.iterations() * c.bytes);
  state.counters["files"] = static_cast<double>(c.texts.size());
}
BENCHMARK(BM_ParseAllSharedBvh)->Unit(benchmark::kMillisecond);

void BM_FormatAllSharedBvh(benchmark::State& state) {
  const Corpus& c = corpus();
  if (c.texts.empty()) {
    state.SkipWithError("no shared data");
    return;
  }
  std::vector<funphase::io::Bvh> parsed;
  for (size_t i = 0; i < c.texts.size(); ++i) parsed.push_back(funphase::io::parse_bvh(c.texts[i], c.names[i]));
  int64_t written = 0;
  for (auto _ : state) {
    for (const funphase::io::Bvh& bvh : parsed) {
      std::string text = funphase::io::format_bvh(bvh);
      written += static_cast<int64_t>(text.size());
      benchmark::DoNotOptimize(text.data());
    }
  }
  state.SetBytesProcessed(written);
}
BENCHMARK(BM_FormatAllSharedBvh)->Unit(benchmark::kMillisecond);
}  // namespace

BENCHMARK_MAIN();
