// The mixture-of-experts network: known answers for the blending.
#include <string>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <torch/torch.h>

#include "funphase/control/controller.h"
#include "funphase/control/controller_run.h"
#include "funphase/core/error.h"
#include "support/test_support.h"

namespace {

using namespace funphase::control;

ControllerNetConfig small_config(int64_t experts) {
  ControllerNetConfig c;
  c.experts = experts;
  c.hidden = 8;
  c.layers = 3;
  c.gating_hidden = 6;
  c.dropout = 0.0;
  c.input_dim = 5;
  c.gating_dim = 3;
  c.output_dim = 4;
  return c;
}

// A plain MLP: ELU after every layer but the last.
torch::Tensor mlp(const torch::Tensor& x, const std::vector<torch::Tensor>& w, const std::vector<torch::Tensor>& b) {
  auto h = x;
  for (size_t l = 0; l < w.size(); ++l) {
    h = torch::matmul(h, w[l].t()) + b[l];
    if (l + 1 < w.size()) h = torch::elu(h);
  }
  return h;
}

TEST(ControllerNet, OneExpertIsAPlainMlp) {
  torch::manual_seed(3);
  ControllerNet net(small_config(1));
  {
    torch::NoGradGuard no_grad;
    for (auto& layer : net->layers) layer->bias.uniform_(-0.5, 0.5);  // biases start at 0: make them count
  }
  net->eval();
  auto x = torch::randn({7, 5}), g = torch::randn({7, 3});
  std::vector<torch::Tensor> w, b;
  for (auto& layer : net->layers) {
    w.push_back(layer->weight[0]);
    b.push_back(layer->bias[0]);
  }
  auto expected = mlp(x, w, b);
  EXPECT_TRUE(torch::allclose(net->forward(x, g), expected, 1e-5, 1e-6));
  // With one expert the gating has nothing to choose: every weight is 1.
  EXPECT_TRUE(torch::allclose(net->blend_weights(g), torch::ones({7, 1})));
}

TEST(ControllerNet, BlendsParametersNotOutputs) {
  torch::manual_seed(4);
  ControllerNet net(small_config(3));
  {
    torch::NoGradGuard no_grad;
    for (auto& layer : net->layers) layer->bias.uniform_(-0.5, 0.5);
  }
  net->eval();
  auto x = torch::randn({2, 5}), g = torch::randn({2, 3});
  auto blend = net->blend_weights(g);
  auto y = net->forward(x, g);
  for (int64_t i = 0; i < 2; ++i) {
    std::vector<torch::Tensor> w, b;
    for (auto& layer : net->layers) {
      w.push_back((blend[i].view({3, 1, 1}) * layer->weight).sum(0));
      b.push_back((blend[i].view({3, 1}) * layer->bias).sum(0));
    }
    auto expected = mlp(x[i].unsqueeze(0), w, b).squeeze(0);
    EXPECT_TRUE(torch::allclose(y[i], expected, 1e-5, 1e-6)) << "sample " << i;
    // Blending the three experts' outputs instead gives another answer (ELU is not linear).
    torch::Tensor mixed = torch::zeros({4});
    for (int64_t k = 0; k < 3; ++k) {
      std::vector<torch::Tensor> wk, bk;
      for (auto& layer : net->layers) {
        wk.push_back(layer->weight[k]);
        bk.push_back(layer->bias[k]);
      }
      mixed = mixed + blend[i][k] * mlp(x[i].unsqueeze(0), wk, bk).squeeze(0);
    }
    EXPECT_GT((mixed - expected).abs().max().item<double>(), 1e-4);
  }
}

TEST(ControllerNet, BlendWeightsArePositiveAndSumToOne) {
  torch::manual_seed(5);
  ControllerNet net(small_config(6));
  net->eval();
  auto blend = net->blend_weights(torch::randn({50, 3}) * 3);
  EXPECT_EQ(blend.sizes(), (std::vector<int64_t>{50, 6}));
  EXPECT_TRUE(torch::allclose(blend.sum(1), torch::ones({50}), 1e-6, 1e-6));
  EXPECT_GT(blend.min().item<double>(), 0.0);
}

TEST(ControllerNet, GatingReactsToThePhase) {
  torch::manual_seed(6);
  ControllerNet net(small_config(4));
  net->eval();
  // Two points of one phase channel's circle, half a cycle apart.
  auto g = torch::tensor({{0.0f, 1.0f, 0.0f}, {0.0f, -1.0f, 0.0f}});
  auto blend = net->blend_weights(g);
  EXPECT_GT((blend[0] - blend[1]).abs().max().item<double>(), 1e-3);
  auto x = torch::randn({1, 5}).expand({2, 5});
  auto y = net->forward(x, g);
  EXPECT_GT((y[0] - y[1]).abs().max().item<double>(), 1e-4) << "same pose, different phase, different output";
}

TEST(ControllerNet, MixtureLinearGradient) {
  torch::manual_seed(7);
  MixtureLinear layer(3, 4, 2);
  layer->to(torch::kFloat64);
  auto blend = torch::softmax(torch::randn({5, 3}, torch::kFloat64), 1);
  funphase::testing::expect_gradient_matches([&](const torch::Tensor& x) { return layer->forward(x, blend); },
                                             torch::randn({5, 4}));
  auto x = torch::randn({5, 4}, torch::kFloat64);
  funphase::testing::expect_gradient_matches([&](const torch::Tensor& w) { return layer->forward(x, w); }, blend);
}

TEST(ControllerNet, StatisticsRoundTripThroughPredict) {
  torch::manual_seed(8);
  ControllerNet net(small_config(2));
  auto im = torch::randn({5}), is = torch::rand({5}) + 0.5, gm = torch::randn({3}), gs = torch::rand({3}) + 0.5;
  auto om = torch::randn({4}), os = torch::rand({4}) + 0.5;
  net->set_statistics(im, is, gm, gs, om, os);
  auto x = torch::randn({3, 5}), g = torch::randn({3, 3});
  net->eval();
  auto expected = net->forward((x - im) / is, (g - gm) / gs) * os + om;
  EXPECT_TRUE(torch::allclose(net->predict(x, g), expected, 1e-5, 1e-6));
  // A constant feature (std 0) is floored, not divided by zero.
  net->set_statistics(im, torch::zeros({5}), gm, gs, om, os);
  EXPECT_TRUE(torch::isfinite(net->predict(x, g)).all().item<bool>());
}

TEST(ControllerNet, RejectsBadSizes) {
  auto c = small_config(0);
  EXPECT_THROW(ControllerNet{c}, funphase::Error);
  c = small_config(2);
  c.input_dim = 0;
  EXPECT_THROW(ControllerNet{c}, funphase::Error);
}

}  // namespace

TEST(ControllerTrainOptions, EveryPresetIsValidAndEachBadValueIsNamed) {
  for (const char* preset : {"tiny", "small", "paper"}) EXPECT_NO_THROW(load_controller_preset(preset).train.validate());
  ControllerTrainOptions o = load_controller_preset("tiny").train;
  o.min_lr = o.lr * 2;
  EXPECT_THROW(o.validate(), funphase::Error);
  o = load_controller_preset("tiny").train;
  o.batch_size = 0;
  try {
    o.validate();
    ADD_FAILURE() << "no error";
  } catch (const funphase::Error& e) {
    EXPECT_EQ(std::string(e.what()), "controller training options: batch_size must be >= 1 (got 0)");
  }
}

TEST(ControllerConfigJson, ReadsStrictlyNamingTheKey) {
  // The controller's config (preset files and run folders) goes through the
  // strict reader: a typo or a fraction where an integer belongs is an error
  // naming the key, not a silent default or a truncation.
  const ControllerConfig preset = load_controller_preset("tiny");
  nlohmann::json j = preset;
  const ControllerConfig back = j.get<ControllerConfig>();
  EXPECT_EQ(nlohmann::json(back), j);
  auto message = [&](const char* section, const char* key, const nlohmann::json& value) {
    nlohmann::json bad = j;
    bad[section][key] = value;
    try {
      (void)bad.get<ControllerConfig>();
    } catch (const funphase::Error& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_EQ(message("net", "hidden", 8.9), "net.hidden: expected an integer, got 8.9");
  EXPECT_EQ(message("train", "stepz", 10), "train.stepz: unknown key");
  EXPECT_EQ(message("features", "use_style", 1), "features.use_style: expected true or false, got 1");
  nlohmann::json top = j;
  top["nett"] = nlohmann::json::object();
  EXPECT_THROW((void)top.get<ControllerConfig>(), funphase::Error);
}
