// c10d process groups (Gloo) with known answers: ranks run as threads of this
// process over a FileStore (support/process_group_threads.h).
#include "funphase/runtime/process_group.h"

#include <gtest/gtest.h>
#include <torch/torch.h>

#include <cmath>
#include <cstdlib>
#include <mutex>
#include <vector>

#include "funphase/core/error.h"
#include "support/process_group_threads.h"

using namespace funphase;
using funphase::testing::run_ranks;

namespace {

struct TwoTensors : torch::nn::Module {
  torch::Tensor a, b, counter;
  TwoTensors() {
    a = register_parameter("a", torch::zeros({2, 3}));
    b = register_parameter("b", torch::zeros({4}));
    counter = register_buffer("counter", torch::zeros({1}));
  }
};

// Sets (and afterwards restores) one environment variable.
class ScopedEnv {
 public:
  ScopedEnv(const char* name, const char* value) : name_(name) {
    if (const char* old = std::getenv(name)) old_ = old, had_ = true;
    if (value) setenv(name, value, 1);
    else unsetenv(name);
  }
  ~ScopedEnv() {
    if (had_) setenv(name_, old_.c_str(), 1);
    else unsetenv(name_);
  }

 private:
  const char* name_;
  std::string old_;
  bool had_ = false;
};

}  // namespace

TEST(ProcessGroup, ThisBuildHasGloo) {
  // Where CMake found the gloo headers (Debian's LibTorch with libgloo-dev,
  // scripts/setup.sh) data-parallel training must not silently go missing;
  // against a wheel without them it is off and says so.
#if FUNPHASE_EXPECT_PROCESS_GROUPS
  EXPECT_TRUE(process_groups_available());
#else
  EXPECT_FALSE(process_groups_available());
  EXPECT_THROW(ProcessGroup(ProcessGroupOptions{}), Error);
#endif
}

TEST(ProcessGroup, AveragesGradientsOverTheRanks) {
  if (!process_groups_available()) GTEST_SKIP() << "built without c10d Gloo";
  std::mutex m;
  std::vector<torch::Tensor> seen(3);
  run_ranks(3, "pg_average", [&](ProcessGroup& g) {
    TwoTensors net;
    // Rank r: gradient of a is r + 1 everywhere, b has no gradient on rank 0.
    net.a.mutable_grad() = torch::full({2, 3}, g.rank() + 1.0);
    if (g.rank() > 0) net.b.mutable_grad() = torch::arange(4, torch::kFloat32) * g.rank();
    g.average_gradients({net.a, net.b});
    std::lock_guard<std::mutex> lock(m);
    seen[static_cast<size_t>(g.rank())] = torch::cat({net.a.grad().reshape({-1}), net.b.grad()});
  });
  // a: (1 + 2 + 3) / 3 = 2; b: (0 + 1 + 2) / 3 · [0, 1, 2, 3] = [0, 1, 2, 3].
  auto expected = torch::cat({torch::full({6}, 2.0f), torch::arange(4, torch::kFloat32)});
  for (int r = 0; r < 3; ++r) EXPECT_TRUE(torch::equal(seen[static_cast<size_t>(r)], expected)) << "rank " << r;
}

TEST(ProcessGroup, AveragesFloat32AndFloat64GradientsApart) {
  if (!process_groups_available()) GTEST_SKIP() << "built without c10d Gloo";
  std::vector<std::pair<double, double>> seen(2);
  run_ranks(2, "pg_dtypes", [&](ProcessGroup& g) {
    auto f32 = torch::zeros({3}, torch::kFloat32).requires_grad_(true);
    auto f64 = torch::zeros({2}, torch::kFloat64).requires_grad_(true);
    f32.mutable_grad() = torch::full({3}, 1.0f + g.rank());           // 1, 2 -> 1.5
    f64.mutable_grad() = torch::full({2}, 1e-12 * (1 + g.rank()), torch::kFloat64);  // kept in float64
    g.average_gradients({f32, f64});
    EXPECT_EQ(f32.grad().scalar_type(), torch::kFloat32);
    EXPECT_EQ(f64.grad().scalar_type(), torch::kFloat64);
    seen[static_cast<size_t>(g.rank())] = {f32.grad()[2].item<double>(), f64.grad()[1].item<double>()};
  });
  for (const auto& [a, b] : seen) {
    EXPECT_DOUBLE_EQ(a, 1.5);
    EXPECT_DOUBLE_EQ(b, 1.5e-12);
  }
}

TEST(ProcessGroup, ANanOnOneRankReachesEveryRank) {
  if (!process_groups_available()) GTEST_SKIP() << "built without c10d Gloo";
  std::vector<bool> nan_seen(2);
  run_ranks(2, "pg_nan", [&](ProcessGroup& g) {
    TwoTensors net;
    net.a.mutable_grad() = torch::ones({2, 3});
    net.b.mutable_grad() = torch::ones({4});
    if (g.rank() == 1) ProcessGroup::poison_gradients({net.a, net.b});
    g.average_gradients({net.a, net.b});
    nan_seen[static_cast<size_t>(g.rank())] = torch::isnan(net.a.grad()).all().item<bool>();
  });
  EXPECT_TRUE(nan_seen[0]);
  EXPECT_TRUE(nan_seen[1]);
}

TEST(ProcessGroup, BroadcastGivesEveryRankThePrimarysWeights) {
  if (!process_groups_available()) GTEST_SKIP() << "built without c10d Gloo";
  std::vector<int> agreed_before(2), agreed_after(2);
  run_ranks(2, "pg_broadcast", [&](ProcessGroup& g) {
    TwoTensors net;
    {
      torch::NoGradGuard no_grad;
      net.a.fill_(g.primary() ? 1.5 : -7.0);
      net.b.copy_(torch::arange(4, torch::kFloat32) * (g.primary() ? 1.0 : 9.0));
      net.counter.fill_(g.primary() ? 42.0 : 0.0);
    }
    agreed_before[static_cast<size_t>(g.rank())] = g.replicas_agree(net);
    g.broadcast_from_primary(net);
    agreed_after[static_cast<size_t>(g.rank())] = g.replicas_agree(net);
    if (!g.primary()) {
      EXPECT_TRUE(torch::equal(net.a, torch::full({2, 3}, 1.5f)));
      EXPECT_TRUE(torch::equal(net.b, torch::arange(4, torch::kFloat32)));
      EXPECT_EQ(net.counter.item<float>(), 42.0f);
    }
  });
  EXPECT_EQ(agreed_before, (std::vector<int>{0, 0}));  // every rank gets the same answer
  EXPECT_EQ(agreed_after, (std::vector<int>{1, 1}));
}

TEST(ProcessGroup, AGradientMissingEverywhereStaysMissing) {
  if (!process_groups_available()) GTEST_SKIP() << "built without c10d Gloo";
  std::vector<int> b_defined(2);
  run_ranks(2, "pg_missing", [&](ProcessGroup& g) {
    TwoTensors net;
    net.a.mutable_grad() = torch::ones({2, 3});  // b is used by no rank
    g.average_gradients({net.a, net.b});
    b_defined[static_cast<size_t>(g.rank())] = net.b.grad().defined();
    EXPECT_TRUE(torch::equal(net.a.grad(), torch::ones({2, 3})));
  });
  // An optimizer skips a parameter without a gradient, as in one process.
  EXPECT_EQ(b_defined, (std::vector<int>{0, 0}));
}

TEST(ProcessGroup, MeanMinAndMaxOfOneNumber) {
  if (!process_groups_available()) GTEST_SKIP() << "built without c10d Gloo";
  run_ranks(4, "pg_scalar", [&](ProcessGroup& g) {
    const double mine = 10.0 * g.rank() - 5.0;  // -5, 5, 15, 25
    EXPECT_DOUBLE_EQ(g.mean(mine), 10.0);
    EXPECT_DOUBLE_EQ(g.min(mine), -5.0);
    EXPECT_DOUBLE_EQ(g.max(mine), 25.0);
    g.barrier();
  });
}

// Every way a gone peer shows in Gloo's errors gets the pointer to the other
// processes' output; a timeout does not (no peer is known to have stopped).
TEST(ProcessGroup, AFailedCollectiveSaysWhenAPeerHasGone) {
  ProcessGroupOptions o;
  o.rank = 1;
  o.world_size = 3;
  const std::string hint = "(another process of the group stopped: its own output says why)";
  for (const char* detail : {"[gloo/transport/tcp/pair.cc:598] Connection closed by peer [127.0.0.1]:4242",
                             "Read error [127.0.0.1]:4242: Connection reset by peer", "Write error: Broken pipe"}) {
    SCOPED_TRACE(detail);
    const std::string message = collective_failure_message(o, "allreduce", detail);
    EXPECT_EQ(message, std::string("process group (rank 1 of 3): allreduce failed: ") + detail + " " + hint);
  }
  const std::string timeout = collective_failure_message(o, "broadcast", "Timed out waiting 1800000ms for recv");
  EXPECT_EQ(timeout, "process group (rank 1 of 3): broadcast failed: Timed out waiting 1800000ms for recv");
}

TEST(ProcessGroup, ReadsTorchrunsEnvironment) {
  ScopedEnv world("WORLD_SIZE", nullptr);
  EXPECT_FALSE(process_group_from_environment().has_value());  // no WORLD_SIZE: one process
  ScopedEnv w("WORLD_SIZE", "4"), r("RANK", "3"), l("LOCAL_RANK", "1"), a("MASTER_ADDR", "node7"),
      p("MASTER_PORT", "29511");
  const auto o = process_group_from_environment();
  ASSERT_TRUE(o.has_value());
  EXPECT_EQ(o->world_size, 4);
  EXPECT_EQ(o->rank, 3);
  EXPECT_EQ(o->local_rank, 1);
  EXPECT_EQ(o->master_addr, "node7");
  EXPECT_EQ(o->master_port, 29511);
  EXPECT_EQ(o->init_method, "env://");
  EXPECT_FALSE(o->agent_store);
  ScopedEnv agent("TORCHELASTIC_USE_AGENT_STORE", "True"), restarts("TORCHELASTIC_RESTART_COUNT", "2");
  const auto elastic = process_group_from_environment();
  EXPECT_TRUE(elastic->agent_store);  // torchrun's agent serves the store
  EXPECT_EQ(elastic->restart_count, 2);
}

TEST(ProcessGroup, RefusesABrokenEnvironmentByName) {
  auto error_of = [] {
    try {
      process_group_from_environment();
    } catch (const Error& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  ScopedEnv w("WORLD_SIZE", "2"), a("MASTER_ADDR", "127.0.0.1"), p("MASTER_PORT", "29500");
  {
    ScopedEnv r("RANK", nullptr);
    EXPECT_NE(error_of().find("RANK is not"), std::string::npos) << error_of();
  }
  {
    ScopedEnv r("RANK", "2");
    EXPECT_NE(error_of().find("RANK=2 is outside 0..1"), std::string::npos) << error_of();
  }
  {
    ScopedEnv r("RANK", "one");
    EXPECT_NE(error_of().find("RANK='one' is not an integer"), std::string::npos) << error_of();
  }
  {
    ScopedEnv r("RANK", "1"), port("MASTER_PORT", "70000");
    EXPECT_NE(error_of().find("MASTER_PORT=70000 is outside"), std::string::npos) << error_of();
  }
  {
    ScopedEnv r("RANK", "99999999999");
    EXPECT_NE(error_of().find("is not an integer"), std::string::npos) << error_of();
  }
  {
    ScopedEnv r("RANK", "1"), addr("MASTER_ADDR", nullptr);
    EXPECT_NE(error_of().find("MASTER_ADDR is not set"), std::string::npos) << error_of();
  }
}

TEST(ProcessGroup, JoiningAloneTimesOutWithAnError) {
  if (!process_groups_available()) GTEST_SKIP() << "built without c10d Gloo";
  ProcessGroupOptions o;
  o.rank = 0;
  o.world_size = 2;  // the other rank never comes
  o.init_method = "file://" + (funphase::testing::temp_dir("pg_alone") / "store").string();
  o.timeout = std::chrono::seconds(1);
  try {
    ProcessGroup g(o);
    FAIL() << "joined a group of two alone";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("process group (rank 0 of 2)"), std::string::npos) << e.what();
  }
}
