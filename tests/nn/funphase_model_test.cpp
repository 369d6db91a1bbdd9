#include "funphase/nn/funphase_model.h"

#include <cmath>
#include <iostream>
#include <string>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <torch/torch.h>

#include "funphase/core/error.h"
#include "support/funphase_inputs.h"
#include "support/test_support.h"

using namespace funphase;
using namespace funphase::nn;

using funphase::testing::query_of;
using funphase::testing::random_input;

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

// set_dropout reaches every transformer block: the tiny preset's encoders
// hold (1 + encoder_depth) blocks per Perceiver block (a cross-attention and
// its self-attentions), its decoders one per decoder block. Dropout changes
// the training-mode output and not the eval-mode one.
TEST(FunPhase, DropoutReachesEveryTransformerBlockAndOnlyTraining) {
  FunPhaseConfig c = load_preset("tiny");
  torch::manual_seed(0);
  FunPhase model(c);
  const int64_t encoder_blocks = (1 + c.encoder_depth) * (c.joint_encoder_blocks + c.root_encoder_blocks);
  MotionInput in = random_input(c, 2, 9, 6, 5);
  torch::NoGradGuard no_grad;
  model->eval();
  const DecodeOutput before = model->forward(in, query_of(in));
  EXPECT_EQ(model->set_dropout(0.3), encoder_blocks + c.joint_decoder_blocks + c.root_decoder_blocks);
  const DecodeOutput eval = model->forward(in, query_of(in));
  EXPECT_TRUE(torch::equal(eval.rot6d, before.rot6d));
  EXPECT_TRUE(torch::equal(eval.root, before.root));
  model->train();
  const DecodeOutput trained = model->forward(in, query_of(in));
  EXPECT_FALSE(torch::allclose(trained.rot6d, before.rot6d, 1e-3, 1e-4));
  model->set_dropout(0);
  const DecodeOutput none = model->forward(in, query_of(in));
  EXPECT_TRUE(torch::equal(none.rot6d, before.rot6d));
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
  for (const char* name : {"tiny", "small", "small_function_ae", "small_frames", "paper"}) {
    FunPhase model(load_preset(name));
    std::cout << "[params] " << name << " " << model->parameter_count() << "\n";
    if (std::string(name) == "paper") {
      EXPECT_NEAR(static_cast<double>(model->parameter_count()), 34e6, 0.15 * 34e6);
    }
  }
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
