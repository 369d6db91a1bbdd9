#include "funphase/nn/config.h"

#include <fstream>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <torch/torch.h>

#include "funphase/core/error.h"
#include "support/test_support.h"

using namespace funphase;
using namespace funphase::nn;

namespace {
void write(const std::filesystem::path& path, const std::string& text) { std::ofstream(path) << text; }

std::string message_of(const std::function<void()>& f) { return funphase::testing::error_message(f); }
}  // namespace

TEST(Config, BadFilesNameFileAndKey) {
  auto dir = funphase::testing::temp_dir("nn_config");
  {
    EXPECT_NE(message_of([] { load_preset("no_such_preset_xyz"); }).find("no_such_preset_xyz"), std::string::npos);
  }
  {
    write(dir / "broken.json", "{ \"channels\": ");
    std::string m = message_of([&] { load_preset((dir / "broken.json").string()); });
    EXPECT_NE(m.find("broken.json"), std::string::npos) << m;
  }
  nlohmann::json good = load_preset("tiny");
  {
    nlohmann::json missing = good;
    missing.erase("joint_dim");
    write(dir / "missing.json", missing.dump());
    std::string m = message_of([&] { load_preset((dir / "missing.json").string()); });
    EXPECT_NE(m.find("missing.json"), std::string::npos) << m;
    EXPECT_NE(m.find("joint_dim"), std::string::npos) << m;
  }
  {
    nlohmann::json typo = good;
    typo["chanels"] = 3;
    write(dir / "typo.json", typo.dump());
    EXPECT_NE(message_of([&] { load_preset((dir / "typo.json").string()); }).find("chanels"), std::string::npos);
  }
  {
    nlohmann::json wrong = good;
    wrong["heads"] = 3;  // does not divide 32
    write(dir / "heads.json", wrong.dump());
    std::string m = message_of([&] { load_preset((dir / "heads.json").string()); });
    EXPECT_NE(m.find("heads.json"), std::string::npos) << m;
    EXPECT_NE(m.find("heads"), std::string::npos) << m;
  }
  {
    nlohmann::json wrong = good;
    wrong["channels"] = "many";
    write(dir / "type.json", wrong.dump());
    EXPECT_NE(message_of([&] { load_preset((dir / "type.json").string()); }).find("channels"), std::string::npos);
  }
  std::filesystem::remove_all(dir);
}

TEST(Config, PresetsLoadAndRoundTrip) {
  for (const char* name : {"tiny", "small", "small_function_ae", "small_frames", "paper"}) {
    FunPhaseConfig config = load_preset(name);
    EXPECT_EQ(config.preset, name);
    nlohmann::json json = config;
    FunPhaseConfig again = json.get<FunPhaseConfig>();
    EXPECT_EQ(nlohmann::json(again), json) << name;
  }
  EXPECT_FALSE(load_preset("small_function_ae").use_phase);
  // small_frames: the small preset with the frame reader and its options.
  const FunPhaseConfig frames = load_preset("small_frames");
  EXPECT_TRUE(frames.latent_from_frames && frames.frame_interpolation && frames.latent_at_query_time);
  FunPhaseConfig as_small = frames;
  as_small.preset = "small";
  as_small.latent_from_frames = as_small.frame_interpolation = as_small.latent_at_query_time = false;
  EXPECT_EQ(nlohmann::json(as_small), nlohmann::json(load_preset("small")));
  FunPhaseConfig trend = load_preset("tiny");
  trend.root_trend = !trend.root_trend;
  trend.root_velocity_input = !trend.root_velocity_input;
  const FunPhaseConfig back = nlohmann::json(trend).get<FunPhaseConfig>();
  EXPECT_EQ(back.root_trend, trend.root_trend);
  EXPECT_EQ(back.root_velocity_input, trend.root_velocity_input);
  // latent_time_queries is written only when on: configs from before it read back equal.
  FunPhaseConfig axis = load_preset("tiny");
  EXPECT_FALSE(nlohmann::json(axis).contains("latent_time_queries"));
  axis.latent_time_queries = true;
  EXPECT_EQ(nlohmann::json(axis)["latent_time_queries"], true);
  EXPECT_TRUE(nlohmann::json(axis).get<FunPhaseConfig>().latent_time_queries);
  auto dir = funphase::testing::temp_dir("nn_config_save");
  FunPhaseConfig tiny = load_preset("tiny");
  save_config((dir / "saved.json").string(), tiny);
  EXPECT_EQ(nlohmann::json(load_preset((dir / "saved.json").string())), nlohmann::json(tiny));
  std::filesystem::remove_all(dir);
}

TEST(Config, JointCodesFollowTheConfig) {
  torch::Tensor a = torch::zeros({4, 4});
  for (int j = 1; j < 4; ++j) a[j - 1][j] = a[j][j - 1] = 1;
  FunPhaseConfig config = load_preset("tiny");
  config.joint_code_dim = 4;
  EXPECT_EQ(joint_codes_for(config, a).sizes(), torch::IntArrayRef({4, 4}));
  config.joint_code = "heat";
  config.heat_times = {1.0, 2.0};
  config.heat_probes = 0;  // default: joint_code_dim / times = 2
  config.validate();
  EXPECT_EQ(joint_codes_for(config, a).sizes(), torch::IntArrayRef({4, 4}));
  config.heat_probes = 3;
  EXPECT_THROW(config.validate(), Error);
}
