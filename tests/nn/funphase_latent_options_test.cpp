// FunPhase's latent options (docs/model.md): queries that read the latent at
// their own time, latent-axis time queries, the shift-equivariant encoder
// head (latent_from_frames) and the equivariant decoder. The core model's
// tests are in funphase_model_test.cpp.
#include "funphase/nn/funphase_model.h"

#include <cmath>
#include <string>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <torch/torch.h>

#include "funphase/core/error.h"
#include "funphase/nn/config.h"
#include "support/funphase_inputs.h"
#include "support/test_support.h"

using namespace funphase;
using namespace funphase::nn;
using funphase::testing::chain_codes;
using funphase::testing::query_of;
using funphase::testing::random_input;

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
  using funphase::testing::parameter_scalars;
  const int64_t readers = parameter_scalars(*Mlp(time_dim, c.joint_dim, c.joint_dim)) +
                          parameter_scalars(*Mlp(time_dim, c.root_dim, c.root_dim)) +
                          parameter_scalars(*PerceiverDecoder(c.joint_dim, 1, c.heads, c.mlp_ratio, c.joint_latents)) +
                          parameter_scalars(*PerceiverDecoder(c.root_dim, 1, c.heads, c.mlp_ratio, c.root_latents));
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

TEST(FunPhase, FrameInterpolationEncodesALinearMotionAlikeFromItsEndFramesOrAllOfThem) {
  // Rotations and root linear in time: the window's two end frames,
  // interpolated, are every frame, so the latent is the same (up to float
  // rounding). Without frame_interpolation the reader holds each end
  // frame's pose over its half of the window instead.
  FunPhaseConfig c = load_preset("tiny");
  c.latent_from_frames = true;
  c.frame_interpolation = true;
  const int64_t frames = std::lround(c.window_seconds * 60.0);
  MotionInput whole = random_input(c, 2, frames, 5, 8);
  torch::Tensor t = whole.times.unsqueeze(-1);  // [B,T,1]
  whole.rot6d = torch::randn({2, 1, 5, 6}) + torch::randn({2, 1, 5, 6}) * t.unsqueeze(-1);
  whole.root = torch::randn({2, 1, 3}) + torch::randn({2, 1, 3}) * t;
  MotionInput ends = whole;
  torch::Tensor pick = torch::tensor({int64_t{0}, frames - 1});
  ends.rot6d = whole.rot6d.index_select(1, pick);
  ends.root = whole.root.index_select(1, pick);
  ends.times = whole.times.index_select(1, pick);
  torch::NoGradGuard no_grad;
  FunPhase model(c);
  torch::Tensor from_whole = model->encode(whole).latent, from_ends = model->encode(ends).latent;
  EXPECT_TRUE(torch::allclose(from_ends, from_whole, 1e-4, 1e-5))
      << (from_ends - from_whole).abs().max().item<double>();
  c.frame_interpolation = false;
  FunPhase nearest(c);
  EXPECT_FALSE(torch::allclose(nearest->encode(ends).latent, nearest->encode(whole).latent, 1e-2, 1e-2));
  // Written only when on, and only with latent_from_frames.
  c.frame_interpolation = true;
  EXPECT_TRUE(nlohmann::json(c).get<FunPhaseConfig>().frame_interpolation);
  EXPECT_FALSE(nlohmann::json(load_preset("tiny")).contains("frame_interpolation"));
  c.latent_from_frames = false;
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
