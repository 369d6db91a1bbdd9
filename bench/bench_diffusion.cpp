// Sampling time of the phase diffusion model, small preset, at the sizes of
// the small autoencoder (32 channel tokens of 4): DDIM with 25, 100 and 900
// steps for one motion window, alone (batch 1) and amortised over a batch of
// 16 (time per motion = time / 16). With guidance != 1 every step runs the
// network on twice the batch. Decoding the sampled window with the
// autoencoder is not included (see bench_nn). The weights are random
// (perturbed from the adaLN-Zero start) since speed does not depend on them.
#include <benchmark/benchmark.h>
#include <torch/torch.h>

#include "funphase/runtime/runtime.h"
#include "funphase/diffusion/config.h"
#include "funphase/diffusion/dit.h"
#include "funphase/diffusion/schedule.h"

namespace {

using namespace funphase::diffusion;

DiffusionTransformer small_model() {
  auto config = load_diffusion_preset("small").model;
  config.tokens = 32;
  config.token_dim = 4;
  config.classes = 5;
  torch::manual_seed(0);
  DiffusionTransformer model(config);
  torch::NoGradGuard g;
  for (auto& p : model->parameters()) p.add_(torch::randn_like(p) * 0.02);
  model->eval();
  return model;
}

// range(0): DDIM steps; range(1): batch; range(2): guidance ×10; range(3): threads.
void BM_DdimSample(benchmark::State& state) {
  funphase::configure_threads(static_cast<int>(state.range(3)));
  auto model = small_model();
  const int64_t steps = state.range(0), batch = state.range(1);
  const double guidance = static_cast<double>(state.range(2)) / 10.0;
  NoiseSchedule schedule(1000, 1e-4, 0.02);
  torch::NoGradGuard g;
  auto cls = torch::zeros({batch}, torch::kInt64), null_cls = torch::full({batch}, 5, torch::kInt64);
  VelocityFn velocity = [&](const torch::Tensor& z, int64_t t) {
    if (guidance == 1.0) return model->forward(z, torch::full({batch}, t, torch::kInt64), cls);
    auto both = model->forward(torch::cat({z, z}), torch::full({2 * batch}, t, torch::kInt64), torch::cat({cls, null_cls}));
    auto c = both.slice(0, 0, batch), u = both.slice(0, batch);
    return u + guidance * (c - u);
  };
  std::mt19937_64 rng(0);
  for (auto _ : state) {
    auto z = ddim_sample(schedule, velocity, randn(rng, {batch, 32, 4}), steps, 0.0, rng);
    benchmark::DoNotOptimize(z.data_ptr<float>());
  }
  state.counters["s_per_motion"] =
      benchmark::Counter(static_cast<double>(batch), benchmark::Counter::kIsIterationInvariantRate |
                                                         benchmark::Counter::kInvert);
}
BENCHMARK(BM_DdimSample)
    ->ArgNames({"steps", "batch", "guidance_x10", "threads"})
    ->Args({25, 1, 10, 1})
    ->Args({100, 1, 10, 1})
    ->Args({900, 1, 10, 1})
    ->Args({25, 16, 10, 1})
    ->Args({100, 16, 10, 1})
    ->Args({900, 16, 10, 1})
    ->Args({100, 1, 20, 1})
    ->Unit(benchmark::kMillisecond)
    ->MeasureProcessCPUTime()
    ->UseRealTime();

// One network evaluation (the unit every DDIM step costs) at batch 1.
void BM_DitForward(benchmark::State& state) {
  funphase::configure_threads(static_cast<int>(state.range(0)));
  auto model = small_model();
  torch::NoGradGuard g;
  auto z = torch::randn({1, 32, 4});
  auto t = torch::full({1}, 500, torch::kInt64), cls = torch::zeros({1}, torch::kInt64);
  for (auto _ : state) benchmark::DoNotOptimize(model->forward(z, t, cls).data_ptr<float>());
  state.counters["parameters"] = static_cast<double>(model->parameter_count());
}
BENCHMARK(BM_DitForward)->ArgNames({"threads"})->Arg(1)->Unit(benchmark::kMicrosecond);

}  // namespace

BENCHMARK_MAIN();
