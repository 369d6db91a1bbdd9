// The one training loop: known answers on a linear least-squares model
// (plain SGD, so every update is a hand-checkable number), clipping and its
// "off", the non-finite refusal, cadences, and exact resume.
#include "funphase/train/step_driver.h"

#include <gtest/gtest.h>
#include <torch/torch.h>

#include <cmath>
#include <fstream>
#include <string>
#include <vector>

#include "funphase/core/error.h"
#include "support/test_support.h"

using namespace funphase;
using namespace funphase::train;

namespace {

// y = w·x with one weight; data drawn from the step's generator.
struct Line : torch::nn::Module {
  torch::Tensor w;
  Line() { w = register_parameter("w", torch::zeros({1})); }
};

StepResult line_step(Line& m, std::mt19937_64& rng) {
  std::normal_distribution<double> n(0.0, 1.0);
  std::vector<float> xs(8);
  for (auto& x : xs) x = static_cast<float>(n(rng));
  auto x = torch::tensor(xs);
  auto y = 3.0 * x;
  StepResult r{(m.w * x - y).pow(2).mean()};
  r.terms.push_back({"w", m.w.detach().squeeze()});
  return r;
}

DriverOptions quiet_options(int64_t steps) {
  DriverOptions o;
  o.steps = steps;
  o.reporting.quiet = true;
  o.log_every = 1;
  return o;
}

std::vector<std::string> lines_of(const std::filesystem::path& p) {
  std::ifstream in(p);
  std::vector<std::string> out;
  for (std::string l; std::getline(in, l);) out.push_back(l);
  return out;
}

}  // namespace

TEST(StepDriver, OneSgdStepMovesTheWeightByLrTimesTheGradient) {
  // Loss (w - 2)^2 at w = 0: gradient -4, SGD lr 0.1 -> w = 0.4 exactly.
  Line m;
  torch::optim::SGD sgd(m.parameters(), torch::optim::SGDOptions(1.0));
  DriverHooks h;
  h.learning_rate = [](int64_t) { return 0.1; };
  h.step = [&](int64_t, std::mt19937_64&) { return StepResult{(m.w - 2.0).pow(2).sum()}; };
  auto r = run_steps(quiet_options(1), h, m, sgd, 0);
  EXPECT_EQ(r.steps_done, 1);
  EXPECT_DOUBLE_EQ(r.last_loss, 4.0);
  EXPECT_NEAR(m.w.item<double>(), 0.4, 1e-7);
}

TEST(StepDriver, GradClipZeroIsOffAndPositiveCapsTheNorm) {
  for (double clip : {0.0, 1.0}) {
    Line m;
    torch::optim::SGD sgd(m.parameters(), torch::optim::SGDOptions(1.0));
    DriverHooks h;
    h.learning_rate = [](int64_t) { return 0.1; };
    h.step = [&](int64_t, std::mt19937_64&) { return StepResult{(m.w - 2.0).pow(2).sum()}; };
    auto o = quiet_options(1);
    o.grad_clip = clip;
    run_steps(o, h, m, sgd, 0);
    // Off: the full gradient (-4) is applied; clipped to norm 1: -1.
    EXPECT_NEAR(m.w.item<double>(), clip == 0.0 ? 0.4 : 0.1, 1e-6) << "grad_clip " << clip;
  }
}

TEST(StepDriver, LearnsTheLineAndLogsEveryStepWithItsTerms) {
  const auto dir = funphase::testing::temp_dir("step_driver");
  Line m;
  torch::optim::SGD sgd(m.parameters(), torch::optim::SGDOptions(1.0));
  DriverHooks h;
  h.learning_rate = [](int64_t) { return 0.1; };
  h.step = [&](int64_t, std::mt19937_64& rng) { return line_step(m, rng); };
  auto o = quiet_options(200);
  o.log = dir / "log.jsonl";
  o.log_every = 50;
  open_run_state(o, m, sgd, torch::kCPU, false);
  auto r = run_steps(o, h, m, sgd, 0);
  EXPECT_NEAR(m.w.item<double>(), 3.0, 1e-4);
  EXPECT_LT(r.recent_loss, 1e-6);
  auto lines = lines_of(o.log);
  ASSERT_EQ(lines.size(), 4u);  // steps 50, 100, 150, 200
  auto last = nlohmann::json::parse(lines.back());
  EXPECT_EQ(last["step"], 200);
  EXPECT_NEAR(last["w"].get<double>(), 3.0, 1e-3);
  EXPECT_DOUBLE_EQ(last["lr"].get<double>(), 0.1);
  EXPECT_TRUE(last.contains("grad_norm"));
}

TEST(StepDriver, ValidationRunsOnItsCadenceAndAfterTheLastStep) {
  Line m;
  torch::optim::SGD sgd(m.parameters(), torch::optim::SGDOptions(1.0));
  std::vector<int64_t> at;
  DriverHooks h;
  h.learning_rate = [](int64_t) { return 0.01; };
  h.step = [&](int64_t, std::mt19937_64& rng) { return line_step(m, rng); };
  h.validate = [&](int64_t done) {
    at.push_back(done);
    return nlohmann::json{{"val_loss", 1.0}};
  };
  auto o = quiet_options(25);
  o.val_every = 10;
  run_steps(o, h, m, sgd, 0);
  EXPECT_EQ(at, (std::vector<int64_t>{10, 20, 25}));
}

TEST(StepDriver, ANonFiniteStepIsSkippedWithoutTouchingTheWeights) {
  // Step 3's loss is NaN, step 6's gradient (d/dw of sqrt(w - w) at 0) is:
  // both are skipped, logged, and the run finishes with 8 updates out of 10.
  const auto dir = funphase::testing::temp_dir("step_driver_skip");
  Line m;
  torch::optim::SGD sgd(m.parameters(), torch::optim::SGDOptions(1.0));
  DriverHooks h;
  h.learning_rate = [](int64_t) { return 0.1; };
  std::vector<double> w_at_step(10, std::nan(""));
  h.step = [&](int64_t step, std::mt19937_64& rng) {
    w_at_step[step] = m.w.item<double>();
    if (step == 3) return StepResult{m.w.sum() * std::nan("")};
    if (step == 6) return StepResult{(m.w - m.w).sqrt().sum()};
    return line_step(m, rng);
  };
  std::vector<std::string> warnings;
  auto o = quiet_options(10);
  o.what = "toy training";
  o.log = dir / "log.jsonl";
  o.reporting.warn = [&](const std::string& w) { warnings.push_back(w); };
  const DriverResult r = run_steps(o, h, m, sgd, 0);
  EXPECT_EQ(r.steps_done, 8);
  EXPECT_EQ(r.steps_skipped, 2);
  EXPECT_EQ(w_at_step[4], w_at_step[3]);  // nothing was stepped with the NaN
  EXPECT_EQ(w_at_step[7], w_at_step[6]);
  ASSERT_EQ(warnings.size(), 2u);
  EXPECT_EQ(warnings[0], "toy training: step 3 skipped (loss is not finite)");
  EXPECT_EQ(warnings[1], "toy training: step 6 skipped (gradient norm is not finite)");
  const auto lines = lines_of(o.log);
  ASSERT_EQ(lines.size(), 10u);
  EXPECT_NE(lines[3].find("\"skipped\":\"loss is not finite\""), std::string::npos) << lines[3];
}

TEST(StepDriver, NonFiniteStepsInARowStopTheRunAndKeepTheLastCheckpoint) {
  const auto dir = funphase::testing::temp_dir("step_driver");
  Line m;
  torch::optim::SGD sgd(m.parameters(), torch::optim::SGDOptions(1.0));
  DriverHooks h;
  h.learning_rate = [](int64_t) { return 0.1; };
  h.step = [&](int64_t step, std::mt19937_64& rng) {
    if (step >= 3) return StepResult{m.w.sum() * std::nan("")};
    return line_step(m, rng);
  };
  auto o = quiet_options(20);
  o.what = "toy training";
  o.checkpoint = dir / "checkpoint.pt";
  o.checkpoint_every = 2;
  o.max_skipped_steps = 4;
  o.reporting.warn = [](const std::string&) {};
  try {
    run_steps(o, h, m, sgd, 0);
    FAIL() << "a NaN loss on every step must stop the run";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("toy training diverged at step 7 (loss is not finite on 5 steps in a row)"),
              std::string::npos)
        << e.what();
  }
  // Checkpoints after the skipped steps hold the last good weights.
  Line back;
  torch::optim::SGD sgd2(back.parameters(), torch::optim::SGDOptions(1.0));
  EXPECT_EQ(open_run_state(o, back, sgd2, torch::kCPU, true), 6);
  funphase::testing::expect_same_parameters(back, m);
}

TEST(StepDriver, WeightsThatOverflowNeverReachACheckpoint) {
  // A finite loss with a huge finite gradient and a huge rate: the step
  // itself is finite, the weight it produces is not (float32 overflow).
  const auto dir = funphase::testing::temp_dir("step_driver_overflow");
  Line m;
  torch::optim::SGD sgd(m.parameters(), torch::optim::SGDOptions(1.0));
  DriverHooks h;
  h.learning_rate = [](int64_t step) { return step < 2 ? 0.1 : 1e30; };
  h.step = [&](int64_t step, std::mt19937_64& rng) {
    if (step < 2) return line_step(m, rng);
    return StepResult{(m.w * -1e10f).sum()};
  };
  auto o = quiet_options(10);
  o.what = "toy training";
  o.checkpoint = dir / "checkpoint.pt";
  o.checkpoint_every = 2;
  try {
    run_steps(o, h, m, sgd, 0);
    FAIL() << "an infinite weight must stop the run at its checkpoint";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("toy training diverged at step 3 (parameter w is not finite; "),
              std::string::npos)
        << e.what();
  }
  EXPECT_FALSE(std::isfinite(m.w.item<double>()));
  Line back;
  torch::optim::SGD sgd2(back.parameters(), torch::optim::SGDOptions(1.0));
  EXPECT_EQ(open_run_state(o, back, sgd2, torch::kCPU, true), 2);
  EXPECT_TRUE(std::isfinite(back.w.item<double>()));
}

TEST(StepDriver, AResumedRunEqualsTheUninterruptedOne) {
  auto run = [](const std::filesystem::path& dir, std::vector<int64_t> stops) {
    double w = 0;
    for (int64_t stop : stops) {
      Line m;
      torch::optim::Adam adam(m.parameters(), torch::optim::AdamOptions(0.05));
      auto o = quiet_options(stop);
      o.checkpoint = dir / "checkpoint.pt";
      o.log = dir / "log.jsonl";
      o.checkpoint_every = 1000;
      const int64_t first = open_run_state(o, m, adam, torch::kCPU, stop != stops.front());
      DriverHooks h;
      h.learning_rate = [](int64_t s) { return 0.05 / (1.0 + s); };  // depends on the step
      h.step = [&](int64_t, std::mt19937_64& rng) { return line_step(m, rng); };
      run_steps(o, h, m, adam, first);
      w = m.w.item<double>();
    }
    return w;
  };
  const auto a = funphase::testing::temp_dir("step_driver_a"), b = funphase::testing::temp_dir("step_driver_b");
  const double straight = run(a, {30});
  const double resumed = run(b, {12, 30});
  EXPECT_EQ(straight, resumed);  // bit for bit
  EXPECT_EQ(lines_of(a / "log.jsonl").size(), lines_of(b / "log.jsonl").size());
}

TEST(StepDriver, AheadGetsTheNextStepsGeneratorOnceThisStepsHookReturns) {
  Line m;
  torch::optim::SGD sgd(m.parameters(), torch::optim::SGDOptions(0.01));
  std::vector<std::pair<int64_t, std::mt19937_64>> ahead;
  std::vector<std::string> order;
  DriverHooks h;
  h.learning_rate = [](int64_t) { return 0.01; };
  h.ahead = [&](int64_t s, const std::mt19937_64& rng) {
    ahead.push_back({s, rng});
    order.push_back("ahead " + std::to_string(s));
  };
  std::vector<std::mt19937_64> given;
  h.step = [&](int64_t s, std::mt19937_64& rng) {
    given.push_back(rng);
    order.push_back("step " + std::to_string(s));
    return line_step(m, rng);
  };
  run_steps(quiet_options(5), h, m, sgd, 2);  // a resumed invocation: steps 2, 3, 4
  ASSERT_EQ(ahead.size(), 2u);  // nothing ahead of the first step run, nor past the last
  EXPECT_EQ(order, (std::vector<std::string>{"step 2", "ahead 3", "step 3", "ahead 4", "step 4"}));
  ASSERT_EQ(given.size(), 3u);
  EXPECT_EQ(ahead[0].first, 3);
  EXPECT_TRUE(ahead[0].second == given[1]);  // the generator step 3 is then given, untouched
  EXPECT_TRUE(ahead[1].second == given[2]);
  EXPECT_FALSE(given[1] == given[2]);
}

TEST(StepDriver, RefusesOptionsThatCannotDriveARun) {
  DriverOptions o;
  o.steps = 0;
  EXPECT_THROW(validate(o), Error);
  o.steps = 5;
  o.log_every = -1;
  EXPECT_THROW(validate(o), Error);
  o.log_every = 10;
  EXPECT_NO_THROW(validate(o));
}
