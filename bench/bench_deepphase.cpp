// Speed of the DeepPhase PAE (nn/deepphase.h) at the deepphase_small preset
// on dog-sized windows: 60 frames at 60 fps, 21 joints (the MANN dog
// skeleton), M = 32 channels, hidden = 21. Compare with bench_nn's FunPhase
// numbers (same window and skeleton).
#include <benchmark/benchmark.h>
#include <torch/torch.h>

#include "funphase/runtime/runtime.h"
#include "funphase/nn/deepphase.h"

namespace {

using namespace funphase::nn;

constexpr int64_t kFrames = 60, kJoints = 21;

void set_threads(benchmark::State& state) { funphase::configure_threads(static_cast<int>(state.range(0))); }

DeepPhaseConfig small_config() {
  DeepPhaseConfig c = load_deepphase_preset("small");
  c.joints = kJoints;
  c.frames = kFrames;
  c.fps = 60.0;
  return c;
}

torch::Tensor make_input(int64_t batch) {
  torch::manual_seed(0);
  return deepphase_features(torch::randn({batch, kFrames, kJoints, 6}), torch::randn({batch, kFrames, 3}));
}

void BM_DeepPhaseSmallTrainStep(benchmark::State& state) {
  set_threads(state);
  const int64_t batch = state.range(1);
  DeepPhase model(small_config());
  auto x = make_input(batch);
  for (auto _ : state) {
    model->zero_grad();
    auto loss = torch::mse_loss(model->forward(x).reconstruction, x);
    loss.backward();
    benchmark::DoNotOptimize(loss.item<float>());
  }
  state.SetItemsProcessed(state.iterations() * batch);
  state.counters["params"] = static_cast<double>(model->parameter_count());
}

void BM_DeepPhaseSmallDecodeOneWindow(benchmark::State& state) {
  set_threads(state);
  DeepPhase model(small_config());
  model->eval();
  torch::NoGradGuard no_grad;
  auto signal = model->rebuild(model->phase(model->encode(make_input(1))));
  for (auto _ : state) {
    auto out = model->decode(signal);
    benchmark::DoNotOptimize(out.data_ptr<float>());
  }
}

void BM_DeepPhaseSmallEncodeOneWindow(benchmark::State& state) {
  set_threads(state);
  DeepPhase model(small_config());
  model->eval();
  torch::NoGradGuard no_grad;
  auto x = make_input(1);
  for (auto _ : state) {
    auto p = model->phase(model->encode(x));
    benchmark::DoNotOptimize(p.shift.data_ptr<float>());
  }
}

}  // namespace

// Arguments: torch intra-op threads[, batch].
BENCHMARK(BM_DeepPhaseSmallTrainStep)->Args({1, 32})->Args({2, 32})->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_DeepPhaseSmallDecodeOneWindow)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_DeepPhaseSmallEncodeOneWindow)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK_MAIN();
