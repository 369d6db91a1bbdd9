#include "funphase/train/checkpoint.h"

#include <gtest/gtest.h>
#include <torch/torch.h>

#include <fstream>

#include "funphase/core/error.h"
#include "support/test_support.h"

using namespace funphase;

namespace {
struct Net : torch::nn::Module {
  Net() { fc = register_module("fc", torch::nn::Linear(4, 3)); }
  torch::nn::Linear fc{nullptr};
};

void one_step(Net& net, torch::optim::AdamW& opt) {
  opt.zero_grad();
  net.fc->forward(torch::ones({2, 4})).pow(2).sum().backward();
  opt.step();
}
}  // namespace

TEST(Checkpoint, RoundTripRestoresWeightsOptimizerAndStep) {
  auto dir = funphase::testing::temp_dir("checkpoint");
  torch::manual_seed(0);
  Net a;
  torch::optim::AdamW opt_a(a.parameters(), torch::optim::AdamWOptions(1e-2));
  one_step(a, opt_a);
  train::save_checkpoint(dir / "ckpt.pt", a, &opt_a, 17);

  torch::manual_seed(99);
  Net b;
  torch::optim::AdamW opt_b(b.parameters(), torch::optim::AdamWOptions(1e-2));
  EXPECT_FALSE(torch::equal(a.fc->weight, b.fc->weight));
  EXPECT_EQ(train::load_checkpoint(dir / "ckpt.pt", b, &opt_b, torch::kCPU), 17);
  EXPECT_TRUE(torch::equal(a.fc->weight, b.fc->weight));
  // Same optimizer state: the next step is identical.
  one_step(a, opt_a);
  one_step(b, opt_b);
  EXPECT_TRUE(torch::equal(a.fc->weight, b.fc->weight));
  std::filesystem::remove_all(dir);
}

TEST(Checkpoint, MissingAndTruncatedFilesAreClearErrors) {
  auto dir = funphase::testing::temp_dir("checkpoint_bad");
  Net a;
  EXPECT_THROW(train::load_checkpoint(dir / "none.pt", a, nullptr, torch::kCPU), Error);
  train::save_checkpoint(dir / "ckpt.pt", a, nullptr, 3);
  auto size = std::filesystem::file_size(dir / "ckpt.pt");
  std::filesystem::resize_file(dir / "ckpt.pt", size / 2);
  try {
    train::load_checkpoint(dir / "ckpt.pt", a, nullptr, torch::kCPU);
    FAIL() << "expected an error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("ckpt.pt"), std::string::npos);
  }
  std::filesystem::remove_all(dir);
}
