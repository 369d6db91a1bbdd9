// Time per generated frame of the motion controller on one thread: one step
// of the network (gating, parameter blending, three blended layers) and a
// whole autoregressive frame along a path (trajectory blending, network,
// state update). Real time at 60 fps is 16.7 ms a frame. Sizes: the MANN dog
// skeleton (21 joints), 13 trajectory samples, 16 phase values (8 channels).
#include <filesystem>

#include <benchmark/benchmark.h>
#include <torch/torch.h>

#include "funphase/control/generate.h"
#include "funphase/runtime/runtime.h"

namespace {

using namespace funphase::control;

TrainedController make_controller(const std::string& preset) {
  TrainedController c;
  auto& info = c.info;
  info.config = load_controller_preset(preset);
  info.fps = 60;
  info.phase = PhaseSource::FunPhase;
  auto& L = info.layout;
  L.joints = 21;
  L.past = info.config.features.past_samples;
  L.future = info.config.features.future_samples;
  L.step_frames = trajectory_step_frames(info.config.features, 60);
  L.phase_dim = 16;
  info.config.net.input_dim = L.input_dim();
  info.config.net.gating_dim = L.gating_dim();
  info.config.net.output_dim = L.output_dim();
  // A 21-joint chain is enough for timing (FK is not in the loop).
  for (int j = 0; j < 21; ++j) {
    info.skeleton.names.push_back(j == 1 ? "LeftUpLeg" : j == 2 ? "RightUpLeg" : "J" + std::to_string(j));
    info.skeleton.parents.push_back(j == 0 ? -1 : j <= 2 ? 0 : j - 1);
    info.skeleton.offsets.push_back({j == 1 ? 10.0 : j == 2 ? -10.0 : 0.0, j == 0 ? 50.0 : -5.0, 0.0});
    info.skeleton.euler_orders.push_back("ZXY");
    info.skeleton.end_sites.emplace_back();
  }
  torch::manual_seed(0);
  c.net = ControllerNet(info.config.net);
  c.net->eval();
  StartState s;
  s.clip = "bench";
  s.pose = torch::randn({L.pose_dim()}) * 0.1;
  s.trajectory = torch::zeros({L.trajectory_dim()});
  s.phase = torch::randn({16});
  c.starts[""] = s;
  return c;
}

void BM_ControllerNetworkStep(benchmark::State& state, const std::string& preset) {
  funphase::configure_threads(1);
  auto c = make_controller(preset);
  auto x = torch::randn({c.info.layout.input_dim()});
  auto g = torch::randn({c.info.layout.gating_dim()});
  for (auto _ : state) benchmark::DoNotOptimize(controller_step(c, x, g));
  state.counters["x_real_time_at_60fps"] =
      benchmark::Counter(1.0 / 60.0, benchmark::Counter::kIsIterationInvariantRate);
}

void BM_ControllerFrameAlongPath(benchmark::State& state, const std::string& preset) {
  funphase::configure_threads(1);
  auto c = make_controller(preset);
  auto path = make_path("circle", 150, 10);
  GenerateOptions options;
  options.seconds = 2;  // 120 frames per iteration
  for (auto _ : state) benchmark::DoNotOptimize(generate_along_path(c, path, options));
  state.SetItemsProcessed(state.iterations() * 120);  // items = frames: frames/s ÷ 60 = × real time
}

BENCHMARK_CAPTURE(BM_ControllerNetworkStep, small, std::string("small"))->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(BM_ControllerNetworkStep, paper, std::string("paper"))->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(BM_ControllerFrameAlongPath, small, std::string("small"))->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_ControllerFrameAlongPath, paper, std::string("paper"))->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
