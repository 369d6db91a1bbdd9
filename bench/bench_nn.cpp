// Speed of the nn module at the small preset's size on a dog-sized batch:
// 16 windows x 60 frames x 21 joints (the MANN dog skeleton), every frame and
// joint decoded. Also compares our Attention with torch::nn::MultiheadAttention
// at the two shapes the model uses (latents <- tokens, queries <- latents).
#include <benchmark/benchmark.h>
#include <torch/torch.h>

#include "funphase/runtime/runtime.h"
#include "funphase/nn/attention.h"
#include "funphase/nn/funphase_model.h"
#include "funphase/nn/graph_encoding.h"
#include "funphase/motion/kinematics.h"
#include "funphase/motion/rotation.h"
#include "funphase/train/losses.h"

namespace {

using namespace funphase::nn;

constexpr int64_t kFrames = 60, kJoints = 21;

void set_threads(benchmark::State& state) { funphase::configure_threads(static_cast<int>(state.range(0))); }

// Joint j hangs off (j-1)/2: a binary tree, as bench/python_peer/bench_peer.py builds it.
std::vector<int64_t> tree_parents(int64_t joints) {
  std::vector<int64_t> parents(static_cast<size_t>(joints), -1);
  for (int64_t j = 1; j < joints; ++j) parents[static_cast<size_t>(j)] = (j - 1) / 2;
  return parents;
}

MotionInput make_input(const FunPhaseConfig& c, int64_t batch, int64_t joints = kJoints) {
  torch::manual_seed(0);
  torch::Tensor a = torch::zeros({joints, joints});
  const auto parents = tree_parents(joints);
  for (int64_t j = 1; j < joints; ++j) a[j][parents[j]] = a[parents[j]][j] = 1;
  MotionInput in;
  in.rot6d = torch::randn({batch, kFrames, joints, 6});
  in.root = torch::randn({batch, kFrames, 3});
  in.times = (torch::arange(kFrames, torch::kFloat32) / 60.0).expand({batch, kFrames}).contiguous();
  in.joint_codes = joint_codes_for(c, a).to(torch::kFloat32).expand({batch, joints, c.joint_code_dim}).contiguous();
  in.joint_mask = torch::ones({batch, joints}, torch::kBool);
  return in;
}

// One training step as funphase train takes it, on random windows: encode,
// decode every frame and joint, the full loss (rotation, root, FK, feet),
// backward, gradient clipping, AdamW. range(0): 0 = small preset at 16 x 60 x
// 21, 1 = paper preset at 32 x 60 x 23 (the Python peer's sizes);
// range(1): threads. bench_peer.py times the same step in PyTorch.
void BM_TrainStepFullLoss(benchmark::State& state) {
  funphase::configure_threads(static_cast<int>(state.range(1)));
  const bool paper = state.range(0) != 0;
  const int64_t batch = paper ? 32 : 16, joints = paper ? 23 : kJoints;
  FunPhaseConfig c = load_preset(paper ? "paper" : "small");
  FunPhase model(c);
  MotionInput in = make_input(c, batch, joints);
  funphase::train::LossInputs li;
  li.target_rot6d = in.rot6d;
  li.target_root = in.root;
  li.query_joints = torch::arange(joints, torch::kInt64);
  li.query_times = in.times;
  li.joint_mask = in.joint_mask;
  li.offsets = torch::randn({batch, joints, 3}) * 10.0;
  li.root_mean = torch::zeros({3});
  li.root_std = torch::full({3}, 30.0f);
  li.skeleton_index = torch::zeros({batch}, torch::kInt64);
  li.parents = {tree_parents(joints)};
  li.feet = {{joints - 2, joints - 1}};
  {
    torch::NoGradGuard no_grad;
    li.target_positions = funphase::motion::forward_kinematics(funphase::motion::sixd_to_matrix(in.rot6d),
                                                               in.root * li.root_std, li.offsets.unsqueeze(1),
                                                               li.parents[0])
                              .positions;
  }
  torch::optim::AdamW optimizer(model->parameters(), torch::optim::AdamWOptions(1e-4).weight_decay(0.0));
  DecodeQuery q{in.times, in.joint_codes};
  for (auto _ : state) {
    optimizer.zero_grad();
    DecodeOutput out = model->forward(in, q);
    li.pred_rot6d = out.rot6d;
    li.pred_root = out.root;
    torch::Tensor loss = funphase::train::funphase_loss(li).total;
    loss.backward();
    torch::nn::utils::clip_grad_norm_(model->parameters(), 1.0);
    optimizer.step();
    benchmark::DoNotOptimize(loss.item<float>());
  }
  state.SetItemsProcessed(state.iterations() * batch);
  state.counters["params"] = static_cast<double>(model->parameter_count());
}

void BM_SmallTrainStep(benchmark::State& state) {
  set_threads(state);
  FunPhaseConfig c = load_preset("small");
  c.use_phase = state.range(1) != 0;
  FunPhase model(c);
  MotionInput in = make_input(c, 16);
  DecodeQuery q{in.times, in.joint_codes};
  for (auto _ : state) {
    model->zero_grad();
    DecodeOutput out = model->forward(in, q);
    torch::Tensor loss = torch::mse_loss(out.rot6d, in.rot6d) + torch::mse_loss(out.root, in.root);
    loss.backward();
    benchmark::DoNotOptimize(loss.item<float>());
  }
  state.SetItemsProcessed(state.iterations() * 16);
  state.counters["params"] = static_cast<double>(model->parameter_count());
}

// One window of the small preset, batch 1, in eval mode, and its encoding.
struct SmallWindow {
  FunPhase model{load_preset("small")};
  MotionInput in;
  torch::Tensor latent;
  SmallWindow() {
    model->eval();
    torch::NoGradGuard no_grad;
    in = make_input(model->config(), 1);
    latent = model->encode(in).decoder_latent;
  }
};

void BM_SmallDecodeOneWindow(benchmark::State& state) {
  set_threads(state);
  SmallWindow w;
  auto& [model, in, latent] = w;
  torch::NoGradGuard no_grad;
  DecodeQuery q{in.times, in.joint_codes};
  for (auto _ : state) {
    DecodeOutput out = model->decode(latent, q);
    benchmark::DoNotOptimize(out.rot6d.data_ptr<float>());
  }
}

// One frame (21 joints) of a window already encoded, as a controller or a
// viewer asks for it. range(1): 0 = decode(latent, query), which redoes the
// unbottleneck and the decoders' context every call; 1 = decode(state,
// query) from prepare_decode, done once per window.
void BM_SmallDecodeOneFrame(benchmark::State& state) {
  set_threads(state);
  SmallWindow w;
  auto& [model, in, latent] = w;
  torch::NoGradGuard no_grad;
  DecoderState prepared = model->prepare_decode(latent);
  DecodeQuery q{in.times.slice(1, 30, 31), in.joint_codes};
  const bool reuse = state.range(1) != 0;
  // range(1) = 2: the prepared state under InferenceMode (no autograd
  // bookkeeping at all, beyond NoGradGuard's).
  std::optional<c10::InferenceMode> inference;
  if (state.range(1) == 2) inference.emplace();
  for (auto _ : state) {
    DecodeOutput out = reuse ? model->decode(prepared, q) : model->decode(latent, q);
    benchmark::DoNotOptimize(out.rot6d.data_ptr<float>());
  }
}

void BM_SmallEncodeOneWindow(benchmark::State& state) {
  set_threads(state);
  SmallWindow w;
  torch::NoGradGuard no_grad;
  for (auto _ : state) {
    EncodeResult enc = w.model->encode(w.in);
    benchmark::DoNotOptimize(enc.decoder_latent.data_ptr<float>());
  }
}

// range(1): 0 = encoder shape (16 latents <- 1260 tokens), 1 = decoder shape (1260 queries <- 16 latents).
std::pair<torch::Tensor, torch::Tensor> attention_inputs(benchmark::State& state) {
  torch::manual_seed(0);
  const int64_t few = 16, many = kFrames * kJoints;
  const bool decoder = state.range(1) != 0;
  torch::Tensor q = torch::randn({16, decoder ? many : few, 64}).requires_grad_(true);
  torch::Tensor kv = torch::randn({16, decoder ? few : many, 64}).requires_grad_(true);
  return {q, kv};
}

void BM_OurAttention(benchmark::State& state) {
  set_threads(state);
  auto [q, kv] = attention_inputs(state);
  Attention attention(64, 4);
  for (auto _ : state) {
    torch::Tensor out = attention(q, kv);
    out.sum().backward();
    benchmark::DoNotOptimize(out.data_ptr<float>());
  }
}

void BM_TorchMultiheadAttention(benchmark::State& state) {
  set_threads(state);
  auto [q, kv] = attention_inputs(state);
  torch::nn::MultiheadAttention attention(torch::nn::MultiheadAttentionOptions(64, 4));
  for (auto _ : state) {
    // torch wants [N,B,d]
    torch::Tensor kv_t = kv.transpose(0, 1);
    auto [out, weights] = attention->forward(q.transpose(0, 1), kv_t, kv_t, torch::Tensor(), /*need_weights=*/false);
    out.sum().backward();
    benchmark::DoNotOptimize(out.data_ptr<float>());
  }
}

}  // namespace

// Arguments: torch intra-op threads[, variant].
// The Laplacian joint code of a star (one hub, J - 1 leaves): its eigenvalue 1
// has multiplicity J - 2, the worst case of the canonical basis's
// Gram-Schmidt over an eigenspace (issue 14: a star of thousands of joints
// once took minutes).
void BM_LaplacianEncodingStar(benchmark::State& state) {
  funphase::configure_threads(1);
  const int64_t joints = state.range(0);
  torch::Tensor adjacency = torch::zeros({joints, joints}, torch::kFloat64);
  adjacency.select(0, 0).fill_(1.0);
  adjacency.select(1, 0).fill_(1.0);
  adjacency[0][0] = 0.0;
  for (auto _ : state) benchmark::DoNotOptimize(laplacian_encoding(adjacency, 16));
}

BENCHMARK(BM_LaplacianEncodingStar)->Arg(64)->Arg(256)->Arg(1024)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_TrainStepFullLoss)->Args({0, 1})->Args({0, 2})->MinTime(3.0)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_TrainStepFullLoss)->Args({1, 2})->Iterations(3)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_SmallTrainStep)->Args({2, 1})->Args({2, 0})->Args({1, 1})->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_SmallDecodeOneWindow)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_SmallDecodeOneFrame)->Args({1, 0})->Args({1, 1})->Args({1, 2})->Unit(benchmark::kMicrosecond)->UseRealTime();
BENCHMARK(BM_SmallEncodeOneWindow)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_OurAttention)->Args({1, 0})->Args({1, 1})->Args({2, 0})->Args({2, 1})->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_TorchMultiheadAttention)->Args({1, 0})->Args({1, 1})->Args({2, 0})->Args({2, 1})->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK_MAIN();
