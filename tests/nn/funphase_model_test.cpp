#include "funphase/nn/funphase_model.h"

#include <cmath>
#include <iostream>
#include <string>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <torch/torch.h>

#include "funphase/core/error.h"
#include "funphase/nn/graph_encoding.h"
#include "support/test_support.h"

using namespace funphase;
using namespace funphase::nn;

namespace {

torch::Tensor chain_codes(int64_t joints, int64_t dim) {
  torch::Tensor a = torch::zeros({joints, joints});
  for (int64_t j = 1; j < joints; ++j) a[j - 1][j] = a[j][j - 1] = 1;
  return laplacian_encoding(a, dim).to(torch::kFloat32);
}

MotionInput random_input(const FunPhaseConfig& c, int64_t batch, int64_t frames, int64_t joints, uint64_t seed) {
  torch::manual_seed(seed);
  MotionInput in;
  in.rot6d = torch::randn({batch, frames, joints, 6});
  in.root = torch::randn({batch, frames, 3});
  in.times = (torch::arange(frames, torch::kFloat32) / 60.0).unsqueeze(0).expand({batch, frames}).contiguous();
  in.joint_codes = chain_codes(joints, c.joint_code_dim).unsqueeze(0).expand({batch, -1, -1}).contiguous();
  in.joint_mask = torch::ones({batch, joints}, torch::kBool);
  return in;
}

DecodeQuery query_of(const MotionInput& in) { return DecodeQuery{in.times, in.joint_codes}; }

}  // namespace

TEST(FunPhase, RejectsInvalidConfig) {
  FunPhaseConfig c = load_preset("tiny");
  c.bottleneck_kernel = c.latent_length + 1;
  EXPECT_THROW(FunPhase{c}, Error);
}

TEST(FunPhase, ShapesOfEveryStage) {
  for (bool use_phase : {true, false}) {
    FunPhaseConfig c = load_preset("tiny");
    c.use_phase = use_phase;
    FunPhase model(c);
    MotionInput in = random_input(c, 3, 10, 5, 1);
    EncodeResult enc = model->encode(in);
    EXPECT_EQ(enc.latent.sizes(), torch::IntArrayRef({3, c.channels, c.latent_length}));
    EXPECT_EQ(enc.decoder_latent.sizes(), enc.latent.sizes());
    EXPECT_EQ(enc.params.has_value(), use_phase);
    if (use_phase) {
      for (const auto& t : {enc.params->shift, enc.params->amplitude, enc.params->frequency, enc.params->offset}) {
        EXPECT_EQ(t.sizes(), torch::IntArrayRef({3, c.channels}));
      }
      EXPECT_TRUE(torch::allclose(model->latent_from_params(*enc.params), enc.decoder_latent, 1e-5, 1e-6));
    } else {
      EXPECT_TRUE(enc.decoder_latent.is_same(enc.latent));
      EXPECT_TRUE(model->phase_layer().is_empty());
    }
    // Decode at other times (between frames) and a subset of joints.
    DecodeQuery q{torch::rand({3, 7}), in.joint_codes.slice(1, 1, 3)};
    DecodeOutput out = model->decode(enc.decoder_latent, q);
    EXPECT_EQ(out.rot6d.sizes(), torch::IntArrayRef({3, 7, 2, 6}));
    EXPECT_EQ(out.root.sizes(), torch::IntArrayRef({3, 7, 3}));
    EXPECT_TRUE(torch::isfinite(out.rot6d).all().item<bool>());
  }
}

TEST(FunPhase, FunctionAeDropsOnlyThePhaseRegressor) {
  FunPhaseConfig c = load_preset("tiny");
  FunPhase with(c);
  c.use_phase = false;
  FunPhase without(c);
  EXPECT_EQ(with->parameter_count() - without->parameter_count(), c.channels * 2 * c.latent_length + 2 * c.channels);
}

TEST(FunPhase, GradientsReachEveryParameter) {
  for (bool use_phase : {true, false}) {
    FunPhaseConfig c = load_preset("tiny");
    c.use_phase = use_phase;
    FunPhase model(c);
    MotionInput in = random_input(c, 2, 6, 4, 2);
    DecodeOutput out = model->forward(in, query_of(in));
    (out.rot6d.pow(2).mean() + out.root.pow(2).mean()).backward();
    for (const auto& p : model->named_parameters()) {
      ASSERT_TRUE(p.value().grad().defined()) << p.key();
      EXPECT_TRUE(torch::isfinite(p.value().grad()).all().item<bool>()) << p.key();
      EXPECT_GT(p.value().grad().abs().sum().item<double>(), 0.0) << p.key();
    }
  }
}

TEST(FunPhase, PaddedJointsDoNotChangeTheEncoding) {
  FunPhaseConfig c = load_preset("tiny");
  FunPhase model(c);
  model->eval();
  model->to(torch::kFloat64);  // float64 so that only real leaks could exceed the tolerance
  MotionInput real = random_input(c, 1, 8, 4, 3);
  // Same window padded to 7 joints with garbage in the padding.
  MotionInput padded = random_input(c, 1, 8, 7, 4);
  padded.rot6d.slice(2, 0, 4).copy_(real.rot6d);
  padded.root.copy_(real.root);
  padded.joint_codes.slice(1, 0, 4).copy_(real.joint_codes);
  padded.joint_mask.slice(1, 4).fill_(false);
  torch::Tensor a = model->encode(real).decoder_latent, b = model->encode(padded).decoder_latent;
  EXPECT_TRUE(torch::allclose(a, b, 1e-10, 1e-12)) << (a - b).abs().max();
  // Without the mask the padding does change it.
  padded.joint_mask.fill_(true);
  EXPECT_FALSE(torch::allclose(a, model->encode(padded).decoder_latent, 1e-3, 1e-4));
  padded.joint_mask.fill_(false);
  EXPECT_THROW(model->encode(padded), c10::Error);
}

TEST(FunPhase, DecodingIsPerQueryAndDeterministic) {
  FunPhaseConfig c = load_preset("tiny");
  FunPhase model(c);
  model->eval();
  MotionInput in = random_input(c, 2, 9, 6, 5);
  torch::Tensor latent = model->encode(in).decoder_latent;
  DecodeOutput full = model->decode(latent, query_of(in));
  DecodeOutput again = model->decode(latent, query_of(in));
  EXPECT_TRUE(torch::equal(full.rot6d, again.rot6d));
  EXPECT_TRUE(torch::equal(full.root, again.root));
  torch::Tensor picked = torch::tensor({4, 1}, torch::kLong);
  DecodeOutput subset = model->decode(latent, DecodeQuery{in.times, in.joint_codes.index_select(1, picked)});
  EXPECT_TRUE(torch::allclose(subset.rot6d, full.rot6d.index_select(2, picked), 1e-5, 1e-6));
  EXPECT_TRUE(torch::allclose(subset.root, full.root, 1e-5, 1e-6));
}

TEST(FunPhase, APreparedWindowDecodesFrameByFrameAsAWhole) {
  FunPhaseConfig c = load_preset("small");
  c.root_trend = true;
  FunPhase model(c);
  model->eval();
  torch::NoGradGuard no_grad;
  MotionInput in = random_input(c, 2, 10, 7, 9);
  torch::Tensor latent = model->encode(in).decoder_latent;
  DecodeOutput whole = model->decode(latent, query_of(in));
  DecoderState state = model->prepare_decode(latent);
  DecodeOutput same = model->decode(state, query_of(in));
  EXPECT_TRUE(torch::equal(same.rot6d, whole.rot6d));  // one code path
  EXPECT_TRUE(torch::equal(same.root, whole.root));
  for (int64_t t = 0; t < 10; ++t) {
    DecodeOutput frame = model->decode(state, DecodeQuery{in.times.slice(1, t, t + 1), in.joint_codes});
    EXPECT_TRUE(torch::allclose(frame.rot6d, whole.rot6d.slice(1, t, t + 1), 1e-5, 1e-6)) << "frame " << t;
    EXPECT_TRUE(torch::allclose(frame.root, whole.root.slice(1, t, t + 1), 1e-5, 1e-6)) << "frame " << t;
  }
}

TEST(FunPhase, OverfitsOneTinyBatch) {
  torch::manual_seed(6);
  FunPhaseConfig c = load_preset("tiny");
  FunPhase model(c);
  MotionInput in = random_input(c, 2, 12, 4, 7);
  // Smooth targets (random 6D would be white noise in time).
  torch::Tensor t = in.times.unsqueeze(-1).unsqueeze(-1);
  in.rot6d = torch::sin(2 * M_PI * 1.5 * t + torch::rand({2, 1, 4, 6}) * 6.28) * torch::rand({2, 1, 4, 6});
  in.root = torch::cos(2 * M_PI * 1.0 * in.times.unsqueeze(-1) + torch::rand({2, 1, 3}) * 6.28);
  torch::optim::Adam adam(model->parameters(), torch::optim::AdamOptions(3e-3));
  auto loss_of = [&] {
    DecodeOutput out = model->forward(in, query_of(in));
    return torch::mse_loss(out.rot6d, in.rot6d) + torch::mse_loss(out.root, in.root);
  };
  const double first = loss_of().item<double>();
  double last = first;
  for (int step = 0; step < 200; ++step) {
    adam.zero_grad();
    torch::Tensor loss = loss_of();
    loss.backward();
    adam.step();
    last = loss.item<double>();
  }
  std::cout << "[overfit] first " << first << " last " << last << "\n";
  EXPECT_LT(last, first / 10.0) << "first " << first << " last " << last;
}

TEST(FunPhase, SaveLoadReproducesOutputsExactly) {
  FunPhaseConfig c = load_preset("tiny");
  FunPhase model(c);
  model->eval();
  MotionInput in = random_input(c, 2, 5, 3, 8);
  DecodeOutput before = model->forward(in, query_of(in));
  auto dir = funphase::testing::temp_dir("nn_save");
  torch::save(model, (dir / "model.pt").string());
  torch::manual_seed(99);  // a differently initialised model
  FunPhase loaded(c);
  torch::load(loaded, (dir / "model.pt").string());
  loaded->eval();
  DecodeOutput after = loaded->forward(in, query_of(in));
  EXPECT_TRUE(torch::equal(before.rot6d, after.rot6d));
  EXPECT_TRUE(torch::equal(before.root, after.root));
  std::filesystem::remove_all(dir);
}

TEST(FunPhase, PresetParameterCounts) {
  for (const char* name : {"tiny", "small", "small_function_ae", "paper"}) {
    FunPhase model(load_preset(name));
    std::cout << "[params] " << name << " " << model->parameter_count() << "\n";
    if (std::string(name) == "paper") {
      EXPECT_NEAR(static_cast<double>(model->parameter_count()), 34e6, 0.15 * 34e6);
    }
  }
}

TEST(FunPhase, LatentAtTimesReadsTheCurvesCircularly) {
  // Two channels of four samples over a 1-s window: samples at 0, 0.25, 0.5, 0.75 s.
  auto latent = torch::tensor({0.0f, 1.0f, 2.0f, 3.0f, 10.0f, 20.0f, 30.0f, 40.0f}).view({1, 2, 4});
  auto times = torch::tensor({0.0f, 0.25f, 0.125f, 0.875f, 1.0f}).view({1, 5});
  auto at = latent_at_times(latent, times, 1.0);  // [1,5,2]
  ASSERT_EQ(at.sizes(), (std::vector<int64_t>{1, 5, 2}));
  const float expected[5][2] = {{0, 10}, {1, 20}, {0.5f, 15}, {1.5f, 25}, {0, 10}};  // 0.875 s: halfway 3 -> 0
  for (int q = 0; q < 5; ++q) {
    for (int c = 0; c < 2; ++c) EXPECT_NEAR(at[0][q][c].item<float>(), expected[q][c], 1e-5) << q << "," << c;
  }
  // A 2-s window stretches the axis: 0.5 s is sample 1.
  EXPECT_NEAR(latent_at_times(latent, torch::tensor({{0.5f}}), 2.0)[0][0][0].item<float>(), 1.0f, 1e-6);
}

TEST(FunPhase, QueriesCanReadTheLatentAtTheirTime) {
  FunPhaseConfig c = load_preset("tiny");
  c.latent_at_query_time = true;
  FunPhase model(c);
  auto in = random_input(c, 2, 12, 5, 3);
  auto enc = model->encode(in);
  auto out = model->decode(enc.decoder_latent, query_of(in));
  EXPECT_EQ(out.rot6d.sizes(), (std::vector<int64_t>{2, 12, 5, 6}));
  // The queries' extra inputs are the C latent values.
  FunPhaseConfig plain = load_preset("tiny");
  EXPECT_EQ(model->parameter_count() - FunPhase(plain)->parameter_count(), c.channels * (c.joint_dim + c.root_dim));
  // The read-out is the last C inputs of the query MLP: those weight
  // columns get gradients only through it.
  out.rot6d.pow(2).mean().backward();
  auto readout = model->named_parameters()["joint_query.fc1.weight"].grad().slice(1, -c.channels);
  EXPECT_GT(readout.abs().sum().item<double>(), 0.0);
}

TEST(FunPhase, RootTrendAddsALineThroughTheWindowCentre) {
  FunPhaseConfig c = load_preset("tiny");
  c.root_trend = true;
  c.window_seconds = 0.5;
  FunPhase model(c);
  EXPECT_EQ(model->parameter_count() - FunPhase(load_preset("tiny"))->parameter_count(), c.root_dim * 3 + 3);
  auto in = random_input(c, 2, 12, 5, 4);
  auto latent = model->encode(in).decoder_latent.detach();
  torch::NoGradGuard no_grad;
  auto head = model->named_parameters()["root_trend.weight"];
  auto bias = model->named_parameters()["root_trend.bias"];
  head.zero_();
  bias.zero_();
  auto flat_out = model->decode(latent, query_of(in));
  bias.copy_(torch::tensor({1.0f, -2.0f, 4.0f}));
  auto sloped_out = model->decode(latent, query_of(in));
  auto flat = flat_out.root, sloped = sloped_out.root;
  // Frame t at t/60 s in a 0.5-s window: (t/60/0.5 - 0.5) · (1, -2, 4) on top.
  for (int64_t t : {0, 5, 11}) {
    const double from_centre = t / 60.0 / 0.5 - 0.5;
    for (int64_t a = 0; a < 3; ++a) {
      const double slope = a == 0 ? 1.0 : (a == 1 ? -2.0 : 4.0);
      EXPECT_NEAR((sloped[1][t][a] - flat[1][t][a]).item<double>(), from_centre * slope, 1e-5) << t << "," << a;
    }
  }
  // The rotations do not depend on it.
  EXPECT_TRUE(torch::equal(sloped_out.rot6d, flat_out.rot6d));
}

TEST(FunPhase, RootVelocityIsTheForwardDifferencePerSecond) {
  // x = 2t, y = t², z = 5 at irregular times 0, 0.1, 0.3, 0.6 s.
  auto times = torch::tensor({{0.0f, 0.1f, 0.3f, 0.6f}});
  auto root = torch::stack({2 * times, times * times, torch::full_like(times, 5.0f)}, -1);  // [1,4,3]
  auto v = root_velocity(root, times);
  ASSERT_EQ(v.sizes(), root.sizes());
  const float y_slope[4] = {0.1f, 0.4f, 0.9f, 0.9f};  // (t1² − t0²)/(t1 − t0) = t0 + t1; the last repeats
  for (int64_t t = 0; t < 4; ++t) {
    EXPECT_NEAR(v[0][t][0].item<float>(), 2.0f, 1e-5) << t;
    EXPECT_NEAR(v[0][t][1].item<float>(), y_slope[t], 1e-5) << t;
    EXPECT_NEAR(v[0][t][2].item<float>(), 0.0f, 1e-6) << t;
  }
  EXPECT_TRUE(torch::equal(root_velocity(root.slice(1, 0, 1), times.slice(1, 0, 1)), torch::zeros({1, 1, 3})));
}

TEST(FunPhase, RootVelocityInputReachesTheEncoder) {
  FunPhaseConfig c = load_preset("tiny");
  c.root_velocity_input = true;
  FunPhase model(c);
  EXPECT_EQ(model->parameter_count() - FunPhase(load_preset("tiny"))->parameter_count(), 3 * c.root_dim);
  auto in = random_input(c, 2, 12, 5, 5);
  torch::NoGradGuard no_grad;
  auto base = model->encode(in).latent;
  // With the position columns of the root embedding zeroed, a constant
  // shift of the root changes nothing (its velocity is the same), a ramp does.
  auto shifted = in;
  auto embed = model->named_parameters()["root_embed.weight"];
  embed.slice(1, 0, 3).zero_();  // only the velocity (and time) columns left
  auto flat = model->encode(in).latent;
  shifted.root = in.root + 3.0f;
  EXPECT_TRUE(torch::allclose(model->encode(shifted).latent, flat, 1e-5, 1e-6));
  shifted.root = in.root + in.times.unsqueeze(-1);
  EXPECT_FALSE(torch::allclose(model->encode(shifted).latent, flat, 1e-3, 1e-3));
  EXPECT_FALSE(torch::allclose(base, flat, 1e-3, 1e-3));
}

namespace {

int64_t count(const torch::nn::Module& m) {
  int64_t n = 0;
  for (const auto& p : m.parameters()) n += p.numel();
  return n;
}

}  // namespace

TEST(FunPhase, LatentTimeQueriesReplaceThePerTokenLinears) {
  FunPhaseConfig c = load_preset("tiny");
  c.latent_time_queries = true;
  FunPhase model(c);
  auto named = model->named_parameters();
  EXPECT_EQ(named.find("joint_to_latent.weight"), nullptr);
  EXPECT_EQ(named.find("root_to_latent.weight"), nullptr);
  ASSERT_NE(named.find("joint_time_query.fc1.weight"), nullptr);
  // Parameters: the two Linear(d -> N) out, per path an MLP(time code -> d -> d)
  // and one Perceiver decoder block with an L-wide head in.
  const int64_t time_dim = model->time_encoding().dim();
  const int64_t linears = (c.joint_dim + 1) * c.latent_length + (c.root_dim + 1) * c.latent_length;
  const int64_t readers = count(*Mlp(time_dim, c.joint_dim, c.joint_dim)) + count(*Mlp(time_dim, c.root_dim, c.root_dim)) +
                          count(*PerceiverDecoder(c.joint_dim, 1, c.heads, c.mlp_ratio, c.joint_latents)) +
                          count(*PerceiverDecoder(c.root_dim, 1, c.heads, c.mlp_ratio, c.root_latents));
  EXPECT_EQ(model->parameter_count(), FunPhase(load_preset("tiny"))->parameter_count() - linears + readers);

  MotionInput in = random_input(c, 3, 10, 5, 6);
  EncodeResult enc = model->encode(in);
  EXPECT_EQ(enc.latent.sizes(), torch::IntArrayRef({3, c.channels, c.latent_length}));
  DecodeOutput out = model->forward(in, query_of(in));
  (out.rot6d.pow(2).mean() + out.root.pow(2).mean()).backward();
  for (const auto& p : model->named_parameters()) {
    ASSERT_TRUE(p.value().grad().defined()) << p.key();
    EXPECT_GT(p.value().grad().abs().sum().item<double>(), 0.0) << p.key();
  }
}

namespace {

// Latent [B,C,N] of a window of 32 frames at 16 fps (2 s, the window) and of
// the same motion two frames later (one latent sample, N = 16), both with
// times from 0. Narrow reader widths (0.02 s, a third of a frame) so that a
// sample reads the frame at its time; kernel-1 bottleneck, no phase layer.
struct ShiftedLatents {
  torch::Tensor first, later;
};
ShiftedLatents latents_two_frames_apart(FunPhaseConfig c) {
  c.use_phase = false;
  c.window_seconds = 2.0;
  c.bottleneck_kernel = 1;
  torch::manual_seed(11);
  FunPhase model(c);
  torch::NoGradGuard no_grad;
  for (auto& p : model->named_parameters()) {
    if (p.key().find("log_width") != std::string::npos) p.value().fill_(std::log(0.02));
    if (p.key().find(".query") != std::string::npos) p.value().normal_();  // content attention on too
  }
  MotionInput clip = random_input(c, 1, 34, 5, 12);
  auto window = [&](int64_t start) {
    MotionInput w = clip;
    w.rot6d = clip.rot6d.narrow(1, start, 32);
    w.root = clip.root.narrow(1, start, 32);
    w.times = (torch::arange(32, torch::kFloat32) / 16.0).unsqueeze(0);
    return model->encode(w).latent;
  };
  return {window(0), window(2)};
}

}  // namespace

TEST(FunPhase, LatentFromFramesMovesTheCurvesWithTheMotion) {
  // Motion two frames later in the window is the same curves one latent
  // sample later: latent_later[n] == latent_first[n+1] away from the ends
  // (the first sample's left neighbour and the last frame's velocity differ).
  FunPhaseConfig c = load_preset("tiny");
  c.latent_from_frames = true;
  auto [first, later] = latents_two_frames_apart(c);
  auto inner_later = later.narrow(2, 1, 13), inner_first = first.narrow(2, 2, 13);
  EXPECT_TRUE(torch::allclose(inner_later, inner_first, 1e-3, 1e-4))
      << (inner_later - inner_first).abs().max().item<double>();
  EXPECT_GT((first.narrow(2, 1, 13) - inner_first).abs().max().item<double>(), 1e-2) << "curves do not vary";
  // The Perceiver encoders (the default) summarise the window as a set with
  // absolute time codes: the same shift does not move their curves.
  auto [p_first, p_later] = latents_two_frames_apart(load_preset("tiny"));
  EXPECT_FALSE(torch::allclose(p_later.narrow(2, 1, 13), p_first.narrow(2, 2, 13), 1e-2, 1e-2));
}

TEST(FunPhase, LatentFromFramesReplacesThePerceiverEncoders) {
  FunPhaseConfig c = load_preset("tiny");
  c.latent_from_frames = true;
  FunPhase model(c);
  auto named = model->named_parameters();
  for (const char* gone : {"joint_embed.weight", "root_embed.weight", "joint_to_latent.weight",
                           "root_to_latent.weight"}) {
    EXPECT_EQ(named.find(gone), nullptr) << gone;
  }
  for (const auto& p : named) {
    EXPECT_EQ(p.key().rfind("joint_encoder", 0), std::string::npos) << p.key();
    EXPECT_EQ(p.key().rfind("root_encoder", 0), std::string::npos) << p.key();
  }
  ASSERT_NE(named.find("joint_frame_reader.log_width"), nullptr);
  // Every parameter learns, the joint mask is honoured (a masked joint's
  // 6D does not reach the latent), and it round-trips through JSON.
  MotionInput in = random_input(c, 2, 10, 5, 6);
  in.joint_mask[1][4] = false;
  EncodeResult enc = model->encode(in);
  MotionInput other = in;
  other.rot6d = in.rot6d.clone();
  other.rot6d.select(2, 4).select(0, 1).add_(5.0);
  EXPECT_TRUE(torch::allclose(model->encode(other).latent[1], enc.latent[1], 1e-5, 1e-6));
  other.rot6d.select(2, 3).select(0, 1).add_(5.0);  // a real joint does
  EXPECT_FALSE(torch::allclose(model->encode(other).latent[1], enc.latent[1], 1e-3, 1e-3));
  {
    torch::NoGradGuard no_grad;  // queries start at zero, where the keys get no gradient
    for (auto& p : model->named_parameters()) {
      if (p.key().find(".query") != std::string::npos) p.value().normal_();
    }
  }
  DecodeOutput out = model->forward(in, query_of(in));
  (out.rot6d.pow(2).mean() + out.root.pow(2).mean()).backward();
  for (const auto& p : model->named_parameters()) {
    ASSERT_TRUE(p.value().grad().defined()) << p.key();
    EXPECT_GT(p.value().grad().abs().sum().item<double>(), 0.0) << p.key();
  }
  EXPECT_TRUE(nlohmann::json(c).get<FunPhaseConfig>().latent_from_frames);
  EXPECT_FALSE(nlohmann::json(load_preset("tiny")).contains("latent_from_frames"));
  c.latent_time_queries = true;
  EXPECT_THROW(c.validate("test"), Error);
}

TEST(FunPhase, EquivariantDecoderMovesItsPosesWithTheLatent) {
  // Rolling the latent by one sample and asking one spacing later gives the
  // same poses, at any query times; the default decoder (curve tokens, a
  // time code in every query) does not.
  FunPhaseConfig c = load_preset("tiny");
  c.window_seconds = 2.0;
  c.latent_at_query_time = true;
  for (bool equivariant : {true, false}) {
    c.equivariant_decoder = equivariant;
    torch::manual_seed(21);
    FunPhase model(c);
    torch::NoGradGuard no_grad;
    torch::Tensor latent = torch::randn({2, c.channels, c.latent_length});
    torch::Tensor times = torch::rand({2, 7}) * c.window_seconds;
    torch::Tensor codes = chain_codes(5, c.joint_code_dim).unsqueeze(0).expand({2, -1, -1});
    const double spacing = c.window_seconds / static_cast<double>(c.latent_length);
    DecodeOutput base = model->decode(latent, {times, codes});
    DecodeOutput moved = model->decode(latent.roll(1, 2), {times + spacing, codes});
    const bool same = torch::allclose(base.rot6d, moved.rot6d, 1e-4, 1e-5) &&
                      torch::allclose(base.root, moved.root, 1e-4, 1e-5);
    EXPECT_EQ(same, equivariant) << (base.rot6d - moved.rot6d).abs().max().item<double>();
  }
  c.equivariant_decoder = true;
  c.latent_at_query_time = false;
  EXPECT_THROW(c.validate("test"), Error);
  c.latent_at_query_time = true;
  c.root_trend = true;
  EXPECT_THROW(c.validate("test"), Error);
  EXPECT_TRUE(nlohmann::json(FunPhaseConfig(c)).get<FunPhaseConfig>().equivariant_decoder);
  EXPECT_FALSE(nlohmann::json(load_preset("tiny")).contains("equivariant_decoder"));  // written only when on
}

TEST(FunPhase, LatentTimeQueriesAskAtTheAxisTimes) {
  // Sample n of every curve is read by a query at n·window_seconds/N. With a
  // single time frequency f the axis code is sin/cos of 2π f n w/N: for
  // f = N/w every sample's code is the same, so the bottleneck sees a
  // constant along the latent axis (and its circular convolution returns
  // one); for f = N/(2w) the codes alternate, and so does the latent.
  // w = 2 s, so reading at n/N instead would swap the two cases.
  FunPhaseConfig c = load_preset("tiny");
  c.latent_time_queries = true;
  c.use_phase = false;  // the latent is the bottleneck's output itself
  c.window_seconds = 2.0;
  c.time_frequencies = 1;
  const double n = static_cast<double>(c.latent_length);
  torch::NoGradGuard no_grad;
  for (bool same : {true, false}) {
    c.time_min_freq = c.time_max_freq = same ? n / c.window_seconds : n / (2 * c.window_seconds);
    torch::manual_seed(3);
    FunPhase model(c);
    auto latent = model->encode(random_input(c, 2, 10, 5, 7)).latent;  // [B,C,N]
    auto step1 = (latent - latent.roll(1, 2)).abs().max().item<double>();
    auto step2 = (latent - latent.roll(2, 2)).abs().max().item<double>();
    if (same) {
      EXPECT_LT(step1, 1e-4) << "f = N/w";
    } else {
      EXPECT_GT(step1, 1e-3) << "f = N/(2w)";
      EXPECT_LT(step2, 1e-4) << "f = N/(2w)";
    }
  }
}
