#include "funphase/nn/deepphase.h"

#include <cmath>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <torch/torch.h>

#include "funphase/core/error.h"
#include "support/test_support.h"

using namespace funphase;
using namespace funphase::nn;

namespace {

DeepPhaseConfig make_config(int64_t joints, int64_t frames, double fps, int64_t channels, int64_t hidden) {
  DeepPhaseConfig c;
  c.preset = "test";
  c.channels = channels;
  c.hidden = hidden;
  c.joints = joints;
  c.frames = frames;
  c.fps = fps;
  return c;
}

// Channel c: A sin(2π (f t − s)) + B on the centred frame times.
struct Sinusoid {
  int64_t cycles;  // whole cycles per window -> f = cycles / window_seconds
  double amplitude, shift, offset;
};

torch::Tensor make_latent(const DeepPhaseConfig& c, const std::vector<Sinusoid>& channels) {
  auto t = DeepPhaseImpl::time_grid(c.frames, c.fps, torch::kFloat64);
  std::vector<torch::Tensor> rows;
  for (const auto& s : channels) {
    const double f = s.cycles / c.window_seconds();
    rows.push_back(s.amplitude * torch::sin(2 * M_PI * (f * t - s.shift)) + s.offset);
  }
  return torch::stack(rows).unsqueeze(0);  // [1,M,N]
}

// Shift regressor set to the Fourier projection at each channel's frequency:
// v0 = Σ x sin(2πft) ∝ cos 2πs, v1 = −Σ x cos(2πft) ∝ sin 2πs.
void set_regressor(DeepPhase& model, const std::vector<Sinusoid>& channels) {
  torch::NoGradGuard no_grad;
  const auto& c = model->config();
  auto t = DeepPhaseImpl::time_grid(c.frames, c.fps, torch::kFloat64);
  auto& layer = model->phase_layer();
  for (size_t k = 0; k < channels.size(); ++k) {
    const double f = channels[k].cycles / c.window_seconds();
    layer->shift_weight[static_cast<int64_t>(k)][0].copy_(torch::sin(2 * M_PI * f * t));
    layer->shift_weight[static_cast<int64_t>(k)][1].copy_(-torch::cos(2 * M_PI * f * t));
  }
  layer->shift_bias.zero_();
}

}  // namespace

TEST(DeepPhase, TimeGridIsCentredOnTheWindow) {
  auto odd = DeepPhaseImpl::time_grid(5, 10.0, torch::kFloat64);
  EXPECT_TRUE(torch::allclose(odd, torch::tensor({-0.2, -0.1, 0.0, 0.1, 0.2}, torch::kFloat64)));
  auto even = DeepPhaseImpl::time_grid(4, 2.0, torch::kFloat64);
  EXPECT_TRUE(torch::allclose(even, torch::tensor({-0.75, -0.25, 0.25, 0.75}, torch::kFloat64)));
}

TEST(DeepPhase, FftLayerRecoversFrequencyAmplitudeOffsetAndShift) {
  // 30 frames at 30 fps: window_seconds 1, bins are whole Hz.
  auto config = make_config(1, 30, 30.0, 4, 2);
  DeepPhase model(config);
  model->to(torch::kFloat64);
  std::vector<Sinusoid> channels = {{1, 1.0, 0.1, 0.0}, {3, 0.5, -0.3, 2.0}, {7, 2.5, 0.45, -1.0}, {14, 0.2, 0.0, 0.3}};
  set_regressor(model, channels);
  auto latent = make_latent(config, channels);
  PhaseParams p = model->phase(latent);
  for (int64_t c = 0; c < 4; ++c) {
    const auto& s = channels[static_cast<size_t>(c)];
    EXPECT_NEAR(p.frequency[0][c].item<double>(), static_cast<double>(s.cycles), 1e-9) << c;  // Hz
    EXPECT_NEAR(p.amplitude[0][c].item<double>(), s.amplitude, 1e-9) << c;
    EXPECT_NEAR(p.offset[0][c].item<double>(), s.offset, 1e-12) << c;
    EXPECT_NEAR(p.shift[0][c].item<double>(), s.shift, 1e-9) << c;
  }
  // The rebuilt channels are the input sinusoids.
  EXPECT_LT((model->rebuild(p) - latent).abs().max().item<double>(), 1e-8);
}

TEST(DeepPhase, FrequencyIsInHertzForAnyWindowLength) {
  // 2 s at 60 fps with an odd frame count (DeepPhase's 121): 4 cycles = 4 / (121/60) Hz.
  auto config = make_config(1, 121, 60.0, 1, 2);
  DeepPhase model(config);
  model->to(torch::kFloat64);
  auto latent = make_latent(config, {{4, 0.8, 0.2, 0.1}});
  PhaseParams p = model->phase(latent);
  EXPECT_NEAR(p.frequency[0][0].item<double>(), 4.0 * 60.0 / 121.0, 1e-9);
  EXPECT_NEAR(p.amplitude[0][0].item<double>(), 0.8, 1e-9);
  EXPECT_NEAR(p.offset[0][0].item<double>(), 0.1, 1e-12);
}

TEST(DeepPhase, RebuildUsesMinusShiftAtTheCentre) {
  auto config = make_config(1, 5, 10.0, 1, 2);  // t = -0.2 .. 0.2, centre t = 0
  DeepPhase model(config);
  PhaseParams p{torch::full({1, 1}, 0.25), torch::full({1, 1}, 2.0), torch::full({1, 1}, 1.0), torch::full({1, 1}, 0.5)};
  auto y = model->rebuild(p);
  // a·sin(2π(f·0 − 0.25)) + b = 2·(−1) + 0.5
  EXPECT_NEAR(y[0][0][2].item<double>(), -1.5, 1e-6);
  // t = 0.1: 2·sin(2π(0.1 − 0.25)) + 0.5
  EXPECT_NEAR(y[0][0][3].item<double>(), 2.0 * std::sin(2 * M_PI * (0.1 - 0.25)) + 0.5, 1e-6);
  auto m = DeepPhaseImpl::manifold(p);
  EXPECT_NEAR(m[0][0].item<double>(), 2.0, 1e-6);  // a·sin(2π·0.25)
  EXPECT_NEAR(m[0][1].item<double>(), 0.0, 1e-6);  // a·cos(2π·0.25)
}

TEST(DeepPhase, FeaturesAreChannelMajorAndRoundTrip) {
  auto rot6d = torch::randn({2, 7, 3, 6});
  auto root = torch::randn({2, 7, 3});
  auto x = deepphase_features(rot6d, root);
  ASSERT_EQ(x.sizes(), (std::vector<int64_t>{2, 21, 7}));
  EXPECT_EQ(x[1][6 * 2 + 4][5].item<float>(), rot6d[1][5][2][4].item<float>());
  EXPECT_EQ(x[0][19][3].item<float>(), root[0][3][1].item<float>());
  auto [r, q] = deepphase_split_features(x);
  EXPECT_TRUE(torch::equal(r, rot6d));
  EXPECT_TRUE(torch::equal(q, root));
}

TEST(DeepPhase, ShapesForOddAndEvenWindows) {
  for (int64_t frames : {9, 10}) {
    auto config = make_config(4, frames, 30.0, 3, 0);
    DeepPhase model(config);
    EXPECT_EQ(model->config().hidden_channels(), 4);  // 0 = joints
    auto out = model->forward(torch::randn({2, 27, frames}));
    EXPECT_EQ(out.reconstruction.sizes(), (std::vector<int64_t>{2, 27, frames}));
    EXPECT_EQ(out.latent.sizes(), (std::vector<int64_t>{2, 3, frames}));
    EXPECT_EQ(out.signal.sizes(), (std::vector<int64_t>{2, 3, frames}));
    EXPECT_EQ(out.params.frequency.sizes(), (std::vector<int64_t>{2, 3}));
    EXPECT_TRUE(out.params.frequency.ge(0).all().item<bool>());
    EXPECT_TRUE(out.params.frequency.le(0.5 * 30.0 + 1e-4).all().item<bool>());  // Nyquist
    EXPECT_TRUE(out.params.shift.ge(-0.5).all().item<bool>() && out.params.shift.lt(0.5).all().item<bool>());
    // Parameters: 4 convs of kernel N, 2 LayerNorms over N, the shift regressor.
    const int64_t n = frames;
    const int64_t expected = (27 * 4 * n + 4) + (4 * 3 * n + 3) + (3 * 4 * n + 4) + (4 * 27 * n + 27) + 4 * n +
                             3 * 2 * n + 3 * 2;
    EXPECT_EQ(model->parameter_count(), expected);
  }
}

TEST(DeepPhase, RejectsWrongInputAndUnresolvedConfig) {
  auto config = make_config(2, 8, 30.0, 2, 0);
  DeepPhase model(config);
  EXPECT_THROW(model->forward(torch::randn({1, 15, 9})), c10::Error);
  config.frames = 0;
  EXPECT_THROW(DeepPhase{config}, Error);
}

TEST(DeepPhase, GradientMatchesFiniteDifferences) {
  auto config = make_config(1, 6, 6.0, 2, 2);
  torch::manual_seed(3);
  DeepPhase model(config);
  model->to(torch::kFloat64);
  auto x = torch::randn({2, 9, 6}, torch::kFloat64);
  funphase::testing::expect_gradient_matches(
      [&](const torch::Tensor& in) { return model->forward(in).reconstruction; }, x, 1e-6, 1e-5);
}

TEST(DeepPhase, OverfitsOneBatch) {
  // Four windows of periodic features (each a few sinusoids of its own phase):
  // what the PAE is built to reproduce.
  auto config = make_config(2, 16, 16.0, 4, 8);
  torch::manual_seed(0);
  DeepPhase model(config);
  auto t = DeepPhaseImpl::time_grid(16, 16.0, torch::kFloat32);
  std::vector<torch::Tensor> windows;
  for (int b = 0; b < 4; ++b) {
    std::vector<torch::Tensor> rows;
    for (int f = 0; f < 15; ++f) {
      rows.push_back(0.5 * torch::sin(2 * M_PI * (2.0 * t + 0.2 * b + 0.05 * f)) + 0.1 * (f % 3));
    }
    windows.push_back(torch::stack(rows));
  }
  auto x = torch::stack(windows);  // [4,15,16]
  torch::optim::Adam optimizer(model->parameters(), torch::optim::AdamOptions(3e-3));
  double first = 0, last = 0;
  for (int step = 0; step < 400; ++step) {
    auto loss = torch::mse_loss(model->forward(x).reconstruction, x);
    if (step == 0) first = loss.item<double>();
    last = loss.item<double>();
    optimizer.zero_grad();
    loss.backward();
    optimizer.step();
  }
  EXPECT_LT(last, 0.01 * first) << "first " << first << " last " << last;
  EXPECT_LT(last, 2e-3);
}

// With circular padding every conv (and, at its initial identity affine, the
// LayerNorm over time) commutes with a circular shift of the window, so the
// latent of a rolled window is the rolled latent; zero padding breaks that at
// the edges (a frame near one end sees padding, its rolled twin does not).
TEST(DeepPhase, CircularPaddingCommutesWithRollingTheWindow) {
  torch::manual_seed(3);
  auto x = torch::randn({2, 6 * 3 + 3, 12}, torch::kFloat64);
  auto rolled = torch::roll(x, {5}, {2});
  for (const std::string padding : {"circular", "zeros"}) {
    auto c = make_config(3, 12, 30.0, 4, 5);
    c.padding = padding;
    DeepPhase model(c);
    model->to(torch::kFloat64);
    torch::NoGradGuard no_grad;
    const double gap = (model->encode(rolled) - torch::roll(model->encode(x), {5}, {2})).abs().max().item<double>();
    // A constant signal decodes to a constant over the window only when circular.
    auto flat = model->decode(torch::ones({1, 4, 12}, torch::kFloat64));
    const double spread = (flat - flat.mean(2, true)).abs().max().item<double>();
    if (padding == "circular") {
      EXPECT_LT(gap, 1e-10);
      EXPECT_LT(spread, 1e-10);
    } else {
      EXPECT_GT(gap, 1e-3);
      EXPECT_GT(spread, 1e-3);
    }
  }
  auto bad = make_config(3, 12, 30.0, 4, 5);
  bad.padding = "reflect";
  EXPECT_THROW(DeepPhase{bad}, Error);
}

TEST(DeepPhaseConfig, PresetsAndJson) {
  auto tiny = load_deepphase_preset("tiny");
  EXPECT_EQ(tiny.preset, "deepphase_tiny");
  EXPECT_EQ(tiny.channels, 8);
  EXPECT_FALSE(tiny.resolved());
  auto small = load_deepphase_preset("deepphase_small");
  EXPECT_EQ(small.channels, 32);  // configs/small.json's FunPhase channel count
  EXPECT_EQ(small.hidden, 0);
  auto resolved = make_config(21, 60, 60.0, 32, 0);
  nlohmann::json j = resolved;
  auto back = j.get<DeepPhaseConfig>();
  EXPECT_EQ(back.joints, 21);
  EXPECT_EQ(back.frames, 60);
  EXPECT_DOUBLE_EQ(back.window_seconds(), 1.0);
  EXPECT_EQ(back.padding, "zeros");
  // Zeros is written as no key, so the JSON of a default config equals what
  // checkpoints written before the key hold (load_checkpoint compares them).
  EXPECT_FALSE(j.contains("padding"));
  auto circular = resolved;
  circular.padding = "circular";
  EXPECT_EQ(nlohmann::json(circular).at("padding"), "circular");
  j["padding"] = "circular";
  EXPECT_EQ(j.get<DeepPhaseConfig>().padding, "circular");
  j.erase("padding");  // a run written before the key pads with zeros
  EXPECT_EQ(j.get<DeepPhaseConfig>().padding, "zeros");
  j["kernel"] = 3;
  EXPECT_THROW(j.get<DeepPhaseConfig>(), Error);
  EXPECT_THROW(load_deepphase_preset("no_such_preset"), Error);
}
