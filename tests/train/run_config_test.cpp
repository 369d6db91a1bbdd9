// Training options and run configs: validation, strict reading, and a run
// built on an autoencoder that changes under it.
#include "funphase/train/run.h"

#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "funphase/core/atomic_file.h"
#include "funphase/core/error.h"
#include "support/test_support.h"
#include "train_fixtures.h"

using namespace funphase;
using namespace funphase::train;
using namespace funphase::train::testing;

TEST(TrainOptionsValidation, RefusesOptionsThatCannotTrainAndNamesThem) {
  using funphase::train::TrainOptions;
  EXPECT_NO_THROW(funphase::train::validate(TrainOptions{}));
  auto message = [](TrainOptions o) {
    try {
      funphase::train::validate(o);
    } catch (const funphase::Error& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  TrainOptions o;
  o.batch_size = 0;
  EXPECT_NE(message(o).find("batch_size"), std::string::npos);
  o = TrainOptions{};
  o.input_whole_window_share = 1.5;
  EXPECT_NE(message(o).find("input_whole_window_share must be in [0, 1] (got 1.5)"), std::string::npos) << message(o);
  o = TrainOptions{};
  o.speed_augment = 0.5;
  EXPECT_NE(message(o).find("speed_augment must be in [0, 0.5) (got 0.5)"), std::string::npos) << message(o);
  o = TrainOptions{};
  o.mirror_augment = 1.5;
  EXPECT_NE(message(o).find("mirror_augment must be in [0, 1] (got 1.5)"), std::string::npos) << message(o);
  o = TrainOptions{};
  o.dropout = 1.0;
  EXPECT_NE(message(o).find("dropout must be in [0, 1) (got 1)"), std::string::npos) << message(o);
  o = TrainOptions{};
  o.weights.fk = -1;
  EXPECT_NE(message(o).find("loss weight fk"), std::string::npos);
  o = TrainOptions{};
  o.lr = 0;
  EXPECT_NE(message(o).find("lr must be"), std::string::npos);
}

TEST(RunConfig, TrainOptionsAreReadStrictlyAndErrorsNameTheFile) {
  const auto dir = funphase::testing::temp_dir("run_config_strict");
  RunConfig c;
  c.model = nn::load_preset("tiny");
  c.sources = data::resolve_sources(data::sources_from_arguments({"synthetic"}, "auto", ""));
  c.train.speed_augment = 0.2;
  c.train.mirror_augment = 0.5;
  save_run_config(dir, c);
  EXPECT_EQ(load_run_config(dir).train.steps, c.train.steps);
  EXPECT_EQ(load_run_config(dir).train.speed_augment, 0.2);
  EXPECT_EQ(load_run_config(dir).train.mirror_augment, 0.5);
  // Dropout is written only when on: runs without it read as before.
  EXPECT_FALSE(nlohmann::json::parse(read_file(dir / "config.json"))["train"].contains("dropout"));
  c.train.dropout = 0.1;
  save_run_config(dir, c);
  EXPECT_EQ(load_run_config(dir).train.dropout, 0.1);
  auto with_train = [&](const char* key, nlohmann::json value) {
    auto j = nlohmann::json::parse(read_file(dir / "config.json"));
    j["train"][key] = value;
    write_text_atomically(dir / "config.json", j.dump());
    return funphase::testing::error_message([&] { load_run_config(dir); });
  };
  const std::string file = (dir / "config.json").string();
  EXPECT_EQ(with_train("steps", 8.9), file + ": train.steps: expected an integer, got 8.9");
  save_run_config(dir, c);
  EXPECT_EQ(with_train("stepz", 10), file + ": train.stepz: unknown key");
  save_run_config(dir, c);
  EXPECT_EQ(with_train("lr", "fast"), file + ": train.lr: expected a number, got \"fast\"");
}

TEST(RunConfig, ARunBuiltOnAnAutoencoderNoticesWhenItChanges) {
  const auto ae = funphase::testing::temp_dir("parent_run");
  write_text_atomically(ae / "checkpoint.pt", "weights, version 1");
  const std::string recorded = run_fingerprint(ae);
  EXPECT_EQ(recorded.size(), 16u);
  EXPECT_NO_THROW(check_parent_run("child/config.json", ae, recorded));
  EXPECT_NO_THROW(check_parent_run("child/config.json", ae, ""));  // a run from before fingerprints
  write_text_atomically(ae / "checkpoint.pt", "weights, version 2");
  const std::string message =
      funphase::testing::error_message([&] { check_parent_run("child/config.json", ae, recorded); });
  EXPECT_EQ(message.rfind("child/config.json: the autoencoder run " + ae.string() + " has changed", 0), 0u) << message;
  EXPECT_NE(funphase::testing::error_message([&] { run_fingerprint(ae / "missing"); }).find("not a run folder"),
            std::string::npos);
}
