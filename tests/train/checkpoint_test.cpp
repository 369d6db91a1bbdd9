#include "funphase/train/checkpoint.h"

#include <gtest/gtest.h>
#include <torch/torch.h>

#include <fstream>

#include "funphase/core/error.h"
#include "funphase/runtime/safetensors.h"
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

namespace {
// The same module names as Net with other sizes, or one tensor more.
struct WiderNet : torch::nn::Module {
  WiderNet() { fc = register_module("fc", torch::nn::Linear(4, 5)); }
  torch::nn::Linear fc{nullptr};
};
struct NetWithExtra : torch::nn::Module {
  NetWithExtra() {
    fc = register_module("fc", torch::nn::Linear(4, 3));
    scale = register_parameter("scale", torch::ones({1}));
  }
  torch::nn::Linear fc{nullptr};
  torch::Tensor scale;
};

std::string load_error(const std::filesystem::path& file, torch::nn::Module& m) {
  return funphase::testing::error_message([&] { train::load_checkpoint(file, m, nullptr, torch::kCPU); });
}
}  // namespace

TEST(Checkpoint, ShapesAndNamesAreCheckedBeforeAnythingLoads) {
  auto dir = funphase::testing::temp_dir("checkpoint_shapes");
  Net small;
  train::save_checkpoint(dir / "ckpt.pt", small, nullptr, 3);
  WiderNet wide;
  const torch::Tensor before = wide.fc->weight.clone();
  EXPECT_EQ(load_error(dir / "ckpt.pt", wide),
            (dir / "ckpt.pt").string() + ": tensor 'fc.weight' has shape [3, 4] in the checkpoint, the model built "
                                         "from the run's config expects [5, 4]");
  EXPECT_TRUE(torch::equal(wide.fc->weight, before));  // nothing was overwritten
  NetWithExtra extra;
  EXPECT_NE(load_error(dir / "ckpt.pt", extra).find("the checkpoint has no tensor 'scale'"), std::string::npos);
  train::save_checkpoint(dir / "extra.pt", extra, nullptr, 3);
  EXPECT_NE(load_error(dir / "extra.pt", small).find("the checkpoint holds 'scale', which the model"),
            std::string::npos)
      << load_error(dir / "extra.pt", small);
  std::filesystem::remove_all(dir);
}

TEST(Checkpoint, PortableWeightsBesideEveryCheckpoint) {
  auto dir = funphase::testing::temp_dir("checkpoint_weights");
  torch::manual_seed(0);
  Net a;
  const nlohmann::json config = {{"width", 3}};
  train::save_checkpoint(dir / "ckpt.pt", a, nullptr, 12, config);
  ASSERT_EQ(train::weights_path(dir / "ckpt.pt"), dir / "ckpt.safetensors");
  SafetensorsFile file = read_safetensors(dir / "ckpt.safetensors");
  ASSERT_EQ(file.tensors.size(), 2u);
  EXPECT_EQ(file.tensors[0].first, "fc.weight");
  EXPECT_TRUE(torch::equal(file.tensors[0].second, a.fc->weight));
  EXPECT_EQ(file.metadata.at("step"), "12");
  EXPECT_EQ(file.metadata.at("format"), "funphase-weights");

  torch::manual_seed(5);
  Net b;
  EXPECT_EQ(train::load_weights(dir / "ckpt.safetensors", b, config), 12);
  EXPECT_TRUE(torch::equal(a.fc->weight, b.fc->weight));
  EXPECT_TRUE(torch::equal(a.fc->bias, b.fc->bias));

  // Inference reads the weights, not the checkpoint: a checkpoint cut in half
  // still serves, and without the weights file the checkpoint is read (and fails).
  std::filesystem::resize_file(dir / "ckpt.pt", std::filesystem::file_size(dir / "ckpt.pt") / 2);
  Net c;
  EXPECT_EQ(train::load_inference_weights(dir / "ckpt.pt", c, torch::kCPU, config), 12);
  EXPECT_TRUE(torch::equal(a.fc->weight, c.fc->weight));
  std::filesystem::remove(dir / "ckpt.safetensors");
  EXPECT_NE(funphase::testing::error_message([&] { train::load_inference_weights(dir / "ckpt.pt", c, torch::kCPU); })
                .find("cannot load checkpoint"),
            std::string::npos);
  std::filesystem::remove_all(dir);
}

TEST(Checkpoint, PortableWeightsAreCheckedBeforeAnythingLoads) {
  auto dir = funphase::testing::temp_dir("checkpoint_weights_bad");
  Net small;
  train::save_weights(dir / "w.safetensors", small, 3, nlohmann::json{{"width", 3}});
  auto error = [&](torch::nn::Module& m, const nlohmann::json& config = nlohmann::json()) {
    return funphase::testing::error_message([&] { train::load_weights(dir / "w.safetensors", m, config); });
  };
  WiderNet wide;
  const torch::Tensor before = wide.fc->weight.clone();
  EXPECT_EQ(error(wide), (dir / "w.safetensors").string() +
                             ": tensor 'fc.weight' is Float [3, 4], the model expects Float [5, 4]");
  EXPECT_TRUE(torch::equal(wide.fc->weight, before));
  NetWithExtra extra;
  EXPECT_NE(error(extra).find("no tensor 'scale'"), std::string::npos);
  Net doubled;
  doubled.to(torch::kFloat64);
  EXPECT_NE(error(doubled).find("is Float [3, 4], the model expects Double [3, 4]"), std::string::npos);
  EXPECT_NE(error(small, nlohmann::json{{"width", 4}}).find("width: 3 in the checkpoint, 4 now"), std::string::npos);
  train::save_weights(dir / "w.safetensors", extra, 3);
  EXPECT_NE(error(small).find("holds 'scale', which the model"), std::string::npos);
  write_safetensors(dir / "w.safetensors", {{"fc.weight", torch::zeros({3, 4})}, {"fc.bias", torch::zeros({3})}});
  EXPECT_NE(error(small).find("not funphase weights of format version 1"), std::string::npos);
  const std::map<std::string, std::string> meta = {{"format", "funphase-weights"}, {"format_version", "1"}};
  auto with = [&](const std::string& key, const std::string& value) {
    auto m = meta;
    m[key] = value;
    write_safetensors(dir / "w.safetensors", {{"fc.weight", torch::zeros({3, 4})}, {"fc.bias", torch::zeros({3})}}, m);
  };
  const torch::Tensor kept = small.fc->weight.clone();
  with("step", "12abc");
  EXPECT_NE(error(small).find("metadata step '12abc' is not a number"), std::string::npos);
  EXPECT_TRUE(torch::equal(small.fc->weight, kept));  // refused before any copy
  with("step", "4");
  EXPECT_EQ(train::load_weights(dir / "w.safetensors", small), 4);
  EXPECT_FALSE(torch::equal(small.fc->weight, kept));  // zeros now
  {
    auto m = meta;
    m["step"] = "4";
    m["model_config"] = "{not json";
    write_safetensors(dir / "w.safetensors", {{"fc.weight", torch::ones({3, 4})}, {"fc.bias", torch::ones({3})}}, m);
  }
  EXPECT_NE(error(small, nlohmann::json{{"width", 3}}).find("metadata model_config is not valid JSON"),
            std::string::npos);
  EXPECT_EQ(small.fc->weight.sum().item<float>(), 0.0f);  // the refused file changed nothing
  std::filesystem::remove_all(dir);
}
