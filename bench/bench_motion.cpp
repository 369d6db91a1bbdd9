// Throughput of the motion module on one training batch's worth of frames:
// 64 windows x 60 frames x 22 joints (the Bandai Namco skeleton's size).
#include <benchmark/benchmark.h>
#include <torch/torch.h>

#include "funphase/runtime/runtime.h"
#include "funphase/motion/kinematics.h"
#include "funphase/motion/rotation.h"

namespace {

constexpr int64_t kWindows = 64, kFrames = 60, kJoints = 22;

// A humanoid tree with the Bandai Namco topology: root, spine chain, head,
// two arms and two legs.
const std::vector<int64_t> kParents = {-1, 0, 1, 2, 3, 4, 3, 6, 7, 8, 3, 10, 11, 12, 1, 14, 15, 16, 1, 18, 19, 20};

struct Inputs {
  torch::Tensor angles, local, root, offsets;
};

Inputs make_inputs(bool requires_grad) {
  torch::manual_seed(0);
  Inputs in;
  in.angles = torch::rand({kWindows, kFrames, kJoints, 3}) * 2 - 1;
  in.local = funphase::motion::euler_to_matrix(in.angles, "ZXY").contiguous();
  if (requires_grad) in.local.requires_grad_(true);
  in.root = torch::randn({kWindows, kFrames, 3}) * 100;
  in.offsets = torch::randn({kJoints, 3}) * 10;
  return in;
}

void set_threads(benchmark::State& state) { funphase::configure_threads(static_cast<int>(state.range(0))); }

void BM_ForwardKinematics(benchmark::State& state) {
  set_threads(state);
  Inputs in = make_inputs(false);
  torch::NoGradGuard no_grad;
  for (auto _ : state) {
    auto fk = funphase::motion::forward_kinematics(in.local, in.root, in.offsets, kParents);
    benchmark::DoNotOptimize(fk.positions.data_ptr<float>());
  }
  state.SetItemsProcessed(state.iterations() * kWindows * kFrames);
  state.counters["frames"] = static_cast<double>(kWindows * kFrames);
}

void BM_ForwardKinematicsBackward(benchmark::State& state) {
  set_threads(state);
  Inputs in = make_inputs(true);
  for (auto _ : state) {
    auto fk = funphase::motion::forward_kinematics(in.local, in.root, in.offsets, kParents);
    fk.positions.sum().backward();
    benchmark::DoNotOptimize(in.local.grad().data_ptr<float>());
  }
  state.SetItemsProcessed(state.iterations() * kWindows * kFrames);
}

void BM_EulerToMatrix(benchmark::State& state) {
  set_threads(state);
  Inputs in = make_inputs(false);
  torch::NoGradGuard no_grad;
  for (auto _ : state) {
    auto m = funphase::motion::euler_to_matrix(in.angles, "ZXY");
    benchmark::DoNotOptimize(m.data_ptr<float>());
  }
  state.SetItemsProcessed(state.iterations() * kWindows * kFrames * kJoints);
}

void BM_SixDToMatrix(benchmark::State& state) {
  set_threads(state);
  Inputs in = make_inputs(false);
  torch::Tensor sixd = funphase::motion::matrix_to_6d(in.local).contiguous();
  torch::NoGradGuard no_grad;
  for (auto _ : state) {
    auto m = funphase::motion::sixd_to_matrix(sixd);
    benchmark::DoNotOptimize(m.data_ptr<float>());
  }
  state.SetItemsProcessed(state.iterations() * kWindows * kFrames * kJoints);
}

}  // namespace

// Argument: torch intra-op threads.
BENCHMARK(BM_ForwardKinematics)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_ForwardKinematicsBackward)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_EulerToMatrix)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_SixDToMatrix)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK_MAIN();
