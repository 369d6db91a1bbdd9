// Style classifier: shapes, the style-frame transform, learning, save/load.
#include <cmath>
#include <cstdio>
#include <fstream>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <torch/torch.h>

#include "funphase/core/error.h"
#include "funphase/data/synthetic.h"
#include "funphase/eval/style_classifier.h"
#include "funphase/eval/style_training.h"
#include "funphase/motion/kinematics.h"
#include "funphase/motion/rotation.h"
#include "support/test_support.h"

namespace funphase::eval {
namespace {

StyleClassifierConfig small_config() {
  StyleClassifierConfig c;
  c.joints = 4;
  c.window_frames = 10;
  c.classes = 3;
  return c;
}

TEST(StyleClassifier, ShapesAndFeatureLayer) {
  torch::manual_seed(0);
  StyleClassifier model(small_config());
  torch::Tensor x = torch::randn({5, 10, 4, 3});
  EXPECT_EQ(model->features(x).sizes(), (std::vector<int64_t>{5, 512}));
  EXPECT_EQ(model->forward(x).sizes(), (std::vector<int64_t>{5, 3}));
  model->eval();
  // forward = last layer applied to the 512-d feature.
  EXPECT_TRUE(torch::allclose(model->forward(x), model->classify_features(model->features(x))));
  // CAMDM's widths: 3J*64*3 + 64 (conv) + 3J*64 + 64 (1x1) ... the flatten
  // layer dominates: 128 * T inputs to 1024.
  int64_t fc1 = 0;
  for (const auto& p : model->named_parameters()) {
    if (p.key() == "fc1.weight") fc1 = p.value().numel();
  }
  EXPECT_EQ(fc1, 128 * 10 * 1024);
  EXPECT_THROW(model->forward(torch::randn({5, 11, 4, 3})), c10::Error);
}

TEST(StyleClassifier, BadConfigNamesTheField) {
  auto c = small_config();
  c.classes = 1;
  try {
    validate_style_classifier_config(c);
    FAIL() << "expected an error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("classes"), std::string::npos);
  }
}

TEST(StyleClassifier, InputStatisticsStandardise) {
  StyleClassifier model(small_config());
  torch::Tensor frames = torch::randn({50, 10, 4, 3}) * 7.0 + 3.0;
  model->set_input_statistics(frames);
  auto buffers = model->named_buffers();
  torch::Tensor mean = buffers["input_mean"], std = buffers["input_std"];
  torch::Tensor flat = frames.reshape({-1, 12});
  EXPECT_TRUE(torch::allclose(mean, flat.mean(0), 1e-4, 1e-4));
  EXPECT_TRUE(torch::allclose(std, flat.std(0), 1e-4, 1e-4));
}

TEST(StyleFrames, RootRelativeFacingAlignedPerFrame) {
  // One frame of a synthetic walker, turned by 0.7 rad and moved: the style
  // frames must not change (heading and floor position removed), and the
  // root joint sits at x = z = 0 with its height kept.
  auto clip = data::synthesize_gait(data::default_gait_styles()[0], 1.0, 30, 3, 0.0);
  auto turned = data::synthesize_gait(data::default_gait_styles()[0], 1.0, 30, 3, 0.7);
  auto frames_of = [](const data::Clip& c) {
    auto pos = motion::forward_kinematics(motion::quat_to_matrix(c.rotations), c.root_positions, c.skeleton).positions;
    return style_frames(pos, c.rotations.select(1, 0), data::find_facing_joints(c.skeleton));
  };
  torch::Tensor a = frames_of(clip), b = frames_of(turned);
  ASSERT_EQ(a.sizes(), (std::vector<int64_t>{30, 21, 3}));
  EXPECT_LT((a - b).abs().max().item<double>(), 1e-2);
  EXPECT_LT(a.select(1, 0).select(1, 0).abs().max().item<double>(), 1e-4);
  EXPECT_LT(a.select(1, 0).select(1, 2).abs().max().item<double>(), 1e-4);
  EXPECT_GT(a.select(1, 0).select(1, 1).min().item<double>(), 50.0);  // hips stay up
  // Facing +Z in every frame: the left hip is at +X.
  auto facing = data::find_facing_joints(clip.skeleton);
  EXPECT_GT(a.select(1, facing.left).select(1, 0).min().item<double>(), 0.0);
  EXPECT_LT(a.select(1, facing.right).select(1, 0).max().item<double>(), 0.0);
}

TEST(StyleFrames, HandComputedTurn) {
  // Two joints: root at (10, 90, 20), facing +X (hips along -Z... right hip
  // at +Z): a joint 5 cm ahead of the root (+X) must land 5 cm along +Z.
  torch::Tensor pos = torch::tensor({{10.0, 90.0, 20.0}, {15.0, 80.0, 20.0}, {10.0, 90.0, 15.0}, {10.0, 90.0, 25.0}})
                          .reshape({1, 4, 3});
  data::FacingJoints facing{2, 3};  // left at z = 15, right at z = 25: forward = (left - right) x up = +X
  torch::Tensor q = style_frames(pos, torch::tensor({{1.0, 0.0, 0.0, 0.0}}), facing);
  EXPECT_NEAR(q[0][1][0].item<double>(), 0.0, 1e-5);
  EXPECT_NEAR(q[0][1][1].item<double>(), 80.0, 1e-5);
  EXPECT_NEAR(q[0][1][2].item<double>(), 5.0, 1e-5);
  EXPECT_NEAR(q[0][2][0].item<double>(), 5.0, 1e-5);  // left hip at +X
}

TEST(StyleWindows, CountsAndContent) {
  torch::Tensor frames = torch::arange(25 * 2 * 3, torch::kFloat32).reshape({25, 2, 3});
  torch::Tensor w = style_windows(frames, 10, 5);
  ASSERT_EQ(w.sizes(), (std::vector<int64_t>{4, 10, 2, 3}));  // starts 0, 5, 10, 15
  EXPECT_TRUE(torch::equal(w[2], frames.slice(0, 10, 20)));
  EXPECT_EQ(style_windows(frames, 30, 5).size(0), 0);
}

TEST(StyleClassifier, OverfitsASmallLabelledBatch) {
  torch::manual_seed(1);
  auto config = small_config();
  config.hidden = 128;  // narrower than CAMDM's 1024 / 512 to keep the test fast
  config.feature_dim = 64;
  StyleClassifier model(config);
  torch::Tensor x = torch::randn({12, 10, 4, 3});
  torch::Tensor y = torch::arange(12, torch::kInt64) % 3;
  model->set_input_statistics(x);
  torch::optim::Adam opt(model->parameters(), torch::optim::AdamOptions(1e-3));
  double first = 0, last = 0;
  for (int step = 0; step < 60; ++step) {
    auto loss = torch::nn::functional::cross_entropy(model->forward(x), y);
    if (step == 0) first = loss.item<double>();
    last = loss.item<double>();
    opt.zero_grad();
    loss.backward();
    opt.step();
  }
  EXPECT_NEAR(first, std::log(3.0), 0.7);
  EXPECT_LT(last, 0.05);
  model->eval();
  EXPECT_TRUE(torch::equal(model->forward(x).argmax(1), y));
}

// The synthetic set's 5 gait styles, 30 fps, 1 s windows: a short training
// must separate them far above chance (20 %) on clips it never saw.
TEST(StyleTraining, SeparatesSyntheticGaitsAndReloads) {
  data::SyntheticOptions so;
  so.clips_per_style = 5;
  so.seconds = 4.0;
  so.fps = 30.0;
  so.seed = 4;
  auto clips = data::synthetic_dataset(so);
  StyleTrainOptions o;
  o.window_frames = 30;
  o.stride = 15;
  o.epochs = 6;
  o.batch_size = 32;
  o.heldout_fraction = 0.2;
  o.split_seed = 2;
  o.reporting.quiet = true;
  auto dir = funphase::testing::temp_dir("style_training");
  auto result = train_style_classifier(clips, o, dir);
  const auto& c = result.classifier;
  EXPECT_EQ(c.classes.size(), 5u);
  EXPECT_EQ(c.heldout_clips, 5);
  EXPECT_EQ(c.train_clips, 20);
  EXPECT_EQ(c.train_windows, 20 * 7);  // (120 - 30) / 15 + 1 windows a clip
  std::printf("held-out accuracy %.3f, train %.3f\n", c.heldout_accuracy, result.train_accuracy);
  EXPECT_GT(c.heldout_accuracy, 0.6) << "chance is 0.2";
  EXPECT_GT(result.train_accuracy, 0.8);

  // The folder: config last, log with one line per epoch.
  ASSERT_TRUE(std::filesystem::exists(dir / "classifier.json"));
  std::ifstream log(dir / "log.jsonl");
  int lines = 0;
  for (std::string line; std::getline(log, line);) ++lines;
  EXPECT_EQ(lines, 6);

  // Save/load reproduces features and logits exactly.
  auto loaded = load_style_classifier(dir, torch::kCPU);
  EXPECT_EQ(loaded.classes, c.classes);
  EXPECT_DOUBLE_EQ(loaded.heldout_accuracy, c.heldout_accuracy);
  torch::Tensor windows = clip_style_windows(loaded, clips[7]);
  ASSERT_EQ(windows.size(0), 7);
  EXPECT_TRUE(torch::equal(style_features(loaded, windows), style_features(c, windows)));
  EXPECT_TRUE(torch::equal(style_logits(loaded, windows), style_logits(c, windows)));
  EXPECT_EQ(style_features(loaded, windows).size(1), 512);

  // A clip at another rate is resampled to the classifier's 30 fps.
  auto at60 = data::synthesize_gait(data::default_gait_styles()[2], 2.0, 60, 9);
  EXPECT_EQ(clip_style_windows(loaded, at60).size(0), (60 - 30) / 15 + 1);
  std::filesystem::remove_all(dir);
}

TEST(StyleTraining, ErrorsNameTheProblem) {
  data::SyntheticOptions so;
  so.clips_per_style = 1;
  so.seconds = 2.0;
  so.fps = 30.0;
  auto clips = data::synthetic_dataset(so);
  StyleTrainOptions o;
  o.reporting.quiet = true;
  o.label_kind = "mood";
  auto dir = funphase::testing::temp_dir("style_training_errors");
  try {
    train_style_classifier(clips, o, dir);
    FAIL() << "expected an error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("'mood'"), std::string::npos) << e.what();
  }
  o.label_kind = "style";
  o.window_frames = 90;  // clips are 60 frames
  EXPECT_THROW(train_style_classifier(clips, o, dir), Error);
  try {
    load_style_classifier(dir / "nothing", torch::kCPU);
    FAIL() << "expected an error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("not a style classifier folder"), std::string::npos) << e.what();
  }
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace funphase::eval
