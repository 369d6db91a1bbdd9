// Cost of the evaluation metrics on one minute of motion at 60 fps with the
// synthetic skeleton (the dog test split is a few minutes of 60 fps motion):
// building the Motion (forward kinematics in float64) and each metric.
#include <benchmark/benchmark.h>
#include <torch/torch.h>

#include "funphase/runtime/runtime.h"
#include "funphase/data/synthetic.h"
#include "funphase/eval/metrics.h"

namespace {

struct Pair {
  funphase::data::Clip clip, noisy;
  std::vector<int64_t> feet;
};

const Pair& inputs() {
  static const Pair pair = [] {
    Pair p;
    const auto& style = funphase::data::default_gait_styles().front();
    p.clip = funphase::data::synthesize_gait(style, 60.0, 60.0, 0);
    p.noisy = p.clip;
    torch::manual_seed(0);
    auto q = p.clip.rotations + 0.01f * torch::randn_like(p.clip.rotations);
    p.noisy.rotations = q / q.norm(2, -1, true);
    p.feet = funphase::eval::select_feet(p.clip.skeleton);
    return p;
  }();
  return pair;
}

void BM_MakeMotion(benchmark::State& state) {
  funphase::configure_threads(1);
  const auto& in = inputs();
  for (auto _ : state) benchmark::DoNotOptimize(funphase::eval::make_motion(in.clip, in.feet).positions);
  state.counters["frames/s"] = benchmark::Counter(static_cast<double>(in.clip.num_frames()) * state.iterations(),
                                                  benchmark::Counter::kIsRate);
}
BENCHMARK(BM_MakeMotion)->Unit(benchmark::kMillisecond);

void BM_Metric(benchmark::State& state, const std::string& name) {
  funphase::configure_threads(1);
  const auto& in = inputs();
  auto ref = funphase::eval::make_motion(in.clip, in.feet);
  auto pred = funphase::eval::make_motion(in.noisy, in.feet, ref.ground_cm);
  auto metric = funphase::eval::make_metric(name);
  for (auto _ : state) {
    auto acc = metric->start();
    acc->add(pred, &ref);
    benchmark::DoNotOptimize(acc->value());
  }
  state.counters["frames/s"] = benchmark::Counter(static_cast<double>(in.clip.num_frames()) * state.iterations(),
                                                  benchmark::Counter::kIsRate);
}
BENCHMARK_CAPTURE(BM_Metric, position, std::string("position_cm"))->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_Metric, rotation, std::string("rotation_rad"))->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_Metric, npss, std::string("npss"))->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_Metric, sliding, std::string("foot_sliding"))->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_Metric, skate, std::string("foot_skate"))->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_Metric, penetration, std::string("penetration_cm"))->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_Metric, acl, std::string("acl"))->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_Metric, coherence, std::string("coherence"))->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
