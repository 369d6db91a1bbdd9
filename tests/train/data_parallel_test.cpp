// The step driver in a data-parallel group: ranks run as threads of this
// process (support/process_group_threads.h). Known answer: two processes
// averaging the gradients of their halves of a batch step exactly as one
// process on the whole batch does (equal halves, mean losses, plain SGD).
#include <gtest/gtest.h>
#include <torch/torch.h>

#include <fstream>
#include <functional>
#include <mutex>
#include <string>
#include <vector>

#include "funphase/core/error.h"
#include "funphase/train/step_driver.h"
#include "funphase/train/training_loop.h"
#include "support/process_group_threads.h"
#include "support/test_support.h"

using namespace funphase;
using namespace funphase::train;
using funphase::testing::run_ranks;

namespace {

// y = w x + b in float64, so that sums in another order agree to 1e-12.
struct Affine : torch::nn::Module {
  torch::Tensor w, b;
  Affine() {
    w = register_parameter("w", torch::zeros({1}, torch::kFloat64));
    b = register_parameter("b", torch::zeros({1}, torch::kFloat64));
  }
};

// Eight fixed samples of y = 3x + 1 plus a wiggle; a rank takes its share.
torch::Tensor samples_x() { return torch::linspace(-2.0, 2.0, 8, torch::kFloat64); }
torch::Tensor samples_y() {
  auto x = samples_x();
  return 3.0 * x + 1.0 + 0.3 * torch::sin(5.0 * x);
}

StepResult affine_loss(Affine& m, int64_t first, int64_t count) {
  auto x = samples_x().narrow(0, first, count), y = samples_y().narrow(0, first, count);
  return StepResult{(m.w * x + m.b - y).pow(2).mean()};
}

DriverOptions options(int64_t steps) {
  DriverOptions o;
  o.steps = steps;
  o.reporting.quiet = true;
  o.log_every = 1;
  return o;
}

// options(steps) for process `g` of a group (the tests own their groups).
DriverOptions group_options(ProcessGroup& g, int64_t steps) {
  auto o = options(steps);
  o.group = std::shared_ptr<ProcessGroup>(&g, [](ProcessGroup*) {});
  return o;
}

// Hooks at the constant rate 0.05 around `step`.
DriverHooks constant_rate(std::function<StepResult(int64_t, std::mt19937_64&)> step) {
  DriverHooks h;
  h.learning_rate = [](int64_t) { return 0.05; };
  h.step = std::move(step);
  return h;
}

// Runs `body` on both ranks of a two-process group, which must fail, and
// returns each rank's funphase::Error message ("" where a rank threw none).
std::vector<std::string> rank_errors(const std::string& name, const std::function<void(ProcessGroup&)>& body) {
  std::vector<std::string> errors(2);
  std::mutex m;
  EXPECT_THROW(run_ranks(2, name,
                         [&](ProcessGroup& g) {
                           try {
                             body(g);
                           } catch (const Error& e) {
                             std::lock_guard<std::mutex> lock(m);
                             errors[static_cast<size_t>(g.rank())] = e.what();
                             throw;
                           }
                         }),
               Error);
  return errors;
}

size_t line_count(const std::filesystem::path& p) {
  std::ifstream in(p);
  size_t n = 0;
  for (std::string l; std::getline(in, l);) ++n;
  return n;
}

}  // namespace

TEST(DataParallel, TwoProcessesOnHalvesStepAsOneOnTheWhole) {
  if (!process_groups_available()) GTEST_SKIP() << "built without c10d Gloo";
  constexpr int64_t kSteps = 25;
  Affine alone;
  torch::optim::SGD sgd_alone(alone.parameters(), torch::optim::SGDOptions(0.05));
  run_steps(options(kSteps), constant_rate([&](int64_t, std::mt19937_64&) { return affine_loss(alone, 0, 8); }),
            alone, sgd_alone, 0);

  std::mutex m;
  std::vector<std::vector<double>> weights(2);
  const auto dir = funphase::testing::temp_dir("dp_halves");
  run_ranks(2, "dp_halves_group", [&](ProcessGroup& g) {
    Affine net;
    if (!g.primary()) {
      // Another start: the driver's broadcast must replace it by the primary's.
      torch::NoGradGuard no_grad;
      net.w.fill_(5.0);
    }
    torch::optim::SGD sgd(net.parameters(), torch::optim::SGDOptions(0.05));
    auto hr = constant_rate([&](int64_t, std::mt19937_64&) { return affine_loss(net, 4 * g.rank(), 4); });
    auto o = group_options(g, kSteps);
    o.log = dir / "log.jsonl";  // the same file for both: only the primary writes it
    o.checkpoint = dir / "checkpoint.pt";
    o.checkpoint_every = 10;
    open_run_state(o, net, sgd, torch::kCPU, false);
    const auto r = run_steps(o, hr, net, sgd, 0);
    EXPECT_EQ(r.steps_done, kSteps);
    EXPECT_EQ(r.items_per_step, 2);  // one item a step on each of two processes
    std::lock_guard<std::mutex> lock(m);
    weights[static_cast<size_t>(g.rank())] = {net.w.item<double>(), net.b.item<double>()};
  });
  EXPECT_EQ(weights[0], weights[1]) << "the replicas must stay bit for bit equal";
  EXPECT_NEAR(weights[0][0], alone.w.item<double>(), 1e-12);
  EXPECT_NEAR(weights[0][1], alone.b.item<double>(), 1e-12);
  EXPECT_GT(weights[0][0], 1.0);  // it learned something: the slope heads for 3
  EXPECT_EQ(line_count(dir / "log.jsonl"), static_cast<size_t>(kSteps));
  std::ifstream in(dir / "log.jsonl");
  std::string first;
  std::getline(in, first);
  EXPECT_EQ(nlohmann::json::parse(first)["processes"], 2);
  EXPECT_TRUE(std::filesystem::exists(dir / "checkpoint.pt"));
}

TEST(DataParallel, ANonFiniteLossOnOneRankSkipsTheStepOnEvery) {
  if (!process_groups_available()) GTEST_SKIP() << "built without c10d Gloo";
  std::mutex m;
  std::vector<std::vector<double>> weights(2);
  std::vector<int64_t> skipped(2);
  run_ranks(2, "dp_nan", [&](ProcessGroup& g) {
    Affine net;
    torch::optim::SGD sgd(net.parameters(), torch::optim::SGDOptions(0.05));
    auto hr = constant_rate([&](int64_t step, std::mt19937_64&) {
      auto r = affine_loss(net, 4 * g.rank(), 4);
      if (step == 2 && g.rank() == 1) r.loss = r.loss * std::nan("");
      return r;
    });
    auto o = group_options(g, 5);
    const auto r = run_steps(o, hr, net, sgd, 0);
    std::lock_guard<std::mutex> lock(m);
    skipped[static_cast<size_t>(g.rank())] = r.steps_skipped;
    weights[static_cast<size_t>(g.rank())] = {net.w.item<double>(), net.b.item<double>()};
  });
  EXPECT_EQ(skipped[0], 1);
  EXPECT_EQ(skipped[1], 1);
  EXPECT_EQ(weights[0], weights[1]);
  EXPECT_TRUE(std::isfinite(weights[0][0]));
}

TEST(DataParallel, ReplicasThatDriftApartStopTheRunBeforeACheckpoint) {
  if (!process_groups_available()) GTEST_SKIP() << "built without c10d Gloo";
  const auto dir = funphase::testing::temp_dir("dp_drift");
  const auto errors = rank_errors("dp_drift_group", [&](ProcessGroup& g) {
    Affine net;
    torch::optim::SGD sgd(net.parameters(), torch::optim::SGDOptions(0.05));
    auto hr = constant_rate([&](int64_t, std::mt19937_64&) { return affine_loss(net, 4 * g.rank(), 4); });
    // Rank 1 changes its own weights after an update: what a
    // nondeterministic kernel or a bug would do.
    hr.after_update = [&](int64_t) {
      torch::NoGradGuard no_grad;
      if (g.rank() == 1) net.b.add_(1e-3);
      return nlohmann::json::object();
    };
    auto o = group_options(g, 4);
    o.checkpoint = dir / "checkpoint.pt";
    o.checkpoint_every = 2;
    run_steps(o, hr, net, sgd, 0);
  });
  for (const auto& e : errors) EXPECT_NE(e.find("replicas diverged"), std::string::npos) << e;
  EXPECT_FALSE(std::filesystem::exists(dir / "checkpoint.pt"));
}

TEST(DataParallel, EachRankDrawsItsOwnStreamAndThePrimaryTheSingleProcesss) {
  if (!process_groups_available()) GTEST_SKIP() << "built without c10d Gloo";
  std::vector<uint64_t> first_draw(2);
  run_ranks(2, "dp_streams", [&](ProcessGroup& g) {
    Affine net;
    torch::optim::SGD sgd(net.parameters(), torch::optim::SGDOptions(0.05));
    auto hr = constant_rate([&](int64_t step, std::mt19937_64& rng) {
      const uint64_t draw = rng();
      if (step == 0) first_draw[static_cast<size_t>(g.rank())] = draw;
      return affine_loss(net, 0, 8);
    });
    auto o = group_options(g, 2);
    o.seed = 5;
    run_steps(o, hr, net, sgd, 0);
  });
  auto single = step_rng(5, 0);
  EXPECT_EQ(first_draw[0], single());  // the primary draws what one process would
  EXPECT_NE(first_draw[1], first_draw[0]);
}

TEST(DataParallel, NonFiniteStepsInARowOnOneRankStopEveryRank) {
  if (!process_groups_available()) GTEST_SKIP() << "built without c10d Gloo";
  const auto errors = rank_errors("dp_nan_stop", [&](ProcessGroup& g) {
    Affine net;
    torch::optim::SGD sgd(net.parameters(), torch::optim::SGDOptions(0.05));
    auto hr = constant_rate([&](int64_t, std::mt19937_64&) {
      auto r = affine_loss(net, 4 * g.rank(), 4);
      if (g.rank() == 1) r.loss = r.loss * std::nan("");  // every step on rank 1
      return r;
    });
    auto o = group_options(g, 10);
    o.max_skipped_steps = 2;
    run_steps(o, hr, net, sgd, 0);
  });
  for (const auto& e : errors) EXPECT_NE(e.find("diverged at step 2"), std::string::npos) << e;
}

TEST(DataParallel, EachRankDrawsItsOwnWindowsAndThePrimaryTheRunsOwn) {
  EXPECT_EQ(rank_seed(7, 0), 7u);
  EXPECT_NE(rank_seed(7, 1), 7u);
  EXPECT_NE(rank_seed(7, 1), rank_seed(7, 2));
  EXPECT_NE(rank_seed(7, 1), rank_seed(8, 1));
  auto a = step_rng(rank_seed(7, 1), 3), b = step_rng(rank_seed(7, 0), 3);
  EXPECT_NE(a(), b());
}

TEST(DataParallel, AResumedGroupRepeatsTheUninterruptedOne) {
  if (!process_groups_available()) GTEST_SKIP() << "built without c10d Gloo";
  // Each rank draws its samples from its step generator (rank-mixed seed) and
  // trains with Adam, whose moments come back from the checkpoint.
  auto train = [](const std::filesystem::path& dir, int64_t steps, bool resume, std::vector<double>& out) {
    std::mutex m;
    run_ranks(2, dir.filename().string() + "_group", [&](ProcessGroup& g) {
      Affine net;
      torch::optim::Adam adam(net.parameters(), torch::optim::AdamOptions(0.05));
      auto hr = constant_rate([&](int64_t, std::mt19937_64& rng) {
        std::normal_distribution<double> n(0.0, 1.0);
        std::vector<double> xs(4);
        for (auto& x : xs) x = n(rng);
        auto x = torch::tensor(xs, torch::kFloat64);
        return StepResult{(net.w * x + net.b - (3.0 * x + 1.0)).pow(2).mean()};
      });
      auto o = group_options(g, steps);
      o.seed = 11;
      o.checkpoint = dir / "checkpoint.pt";
      o.checkpoint_every = 3;
      const int64_t first = open_run_state(o, net, adam, torch::kCPU, resume);
      run_steps(o, hr, net, adam, first);
      std::lock_guard<std::mutex> lock(m);
      if (g.primary()) out = {net.w.item<double>(), net.b.item<double>()};
    });
  };
  std::vector<double> whole, resumed;
  const auto a = funphase::testing::temp_dir("dp_whole"), b = funphase::testing::temp_dir("dp_resumed");
  train(a, 6, false, whole);
  train(b, 3, false, resumed);
  train(b, 6, true, resumed);
  EXPECT_EQ(whole, resumed);
}
