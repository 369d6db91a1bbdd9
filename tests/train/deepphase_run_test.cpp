// DeepPhase runs on the synthetic gaits with the tiny PAE preset: loss,
// run folder, exact resume, loading, whole clips and the phase manifold.
#include "funphase/train/deepphase_run.h"

#include <fstream>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <torch/torch.h>

#include "funphase/core/atomic_file.h"
#include "funphase/core/error.h"
#include "funphase/data/batch.h"
#include "funphase/data/resample.h"
#include "funphase/data/synthetic.h"
#include "funphase/motion/rotation.h"
#include "funphase/train/checkpoint.h"
#include "support/test_support.h"
#include "train_fixtures.h"

using namespace funphase;
using namespace funphase::train;
using namespace funphase::train::testing;

namespace {

data::Clip test_clip(double seconds = 2.5) {
  data::SyntheticOptions s;
  s.clips_per_style = 1;
  s.seconds = seconds;
  s.fps = 30.0;
  s.seed = 7;
  return data::synthetic_dataset(s).front();
}

}  // namespace

TEST(DeepPhaseLoss, IsTheMseOverRealJointsAndTheRoot) {
  // Two joints (15 features), 2 frames; the prediction is off by 1 on every
  // feature of joint 1 and by 2 on the root's x.
  auto target = torch::zeros({1, 15, 2});
  auto pred = target.clone();
  pred.slice(1, 6, 12).fill_(1.0f);
  pred[0][12].fill_(2.0f);
  auto all = torch::ones({1, 2}, torch::kBool);
  // (6·2·1 + 2·4) / (15·2)
  EXPECT_NEAR(deepphase_loss(pred, target, all).item<double>(), 20.0 / 30.0, 1e-6);
  EXPECT_NEAR(deepphase_loss(pred, target, all).item<double>(), torch::mse_loss(pred, target).item<double>(), 1e-6);
  // Joint 1 masked out (padding): only the root error remains, over 9 features.
  auto first_only = torch::tensor({true, false}).view({1, 2});
  EXPECT_NEAR(deepphase_loss(pred, target, first_only).item<double>(), 8.0 / 18.0, 1e-6);
}

TEST(DeepPhaseRun, ResolvesSizesFromTheData) {
  auto dataset = small_dataset();
  auto model = nn::load_deepphase_preset("tiny");
  resolve_deepphase_config(model, dataset);
  EXPECT_EQ(model.joints, dataset.max_joints());
  EXPECT_EQ(model.frames, 30);
  EXPECT_DOUBLE_EQ(model.fps, 30.0);
  EXPECT_DOUBLE_EQ(model.window_seconds(), 1.0);
  model.frames = 60;  // a run trained on another window
  EXPECT_THROW(resolve_deepphase_config(model, dataset), Error);
}

TEST(DeepPhaseRun, TheConfigKeepsTheAugmentationsAndPrecisionAResumeNeeds) {
  auto config = tiny_deepphase_config(3);
  config.train.speed_augment = 0.2;
  config.train.mirror_augment = 0.5;
  config.train.precision = "bf16";
  auto dir = funphase::testing::temp_dir("deepphase_config_keys");
  save_deepphase_run_config(dir, config);
  const auto back = load_deepphase_run_config(dir);
  EXPECT_EQ(back.train.speed_augment, 0.2);
  EXPECT_EQ(back.train.mirror_augment, 0.5);
  EXPECT_EQ(back.train.precision, "bf16");
}

TEST(DeepPhaseRun, WritesTheRunFolderAndResumesExactly) {
  auto dataset = small_dataset();
  auto straight = funphase::testing::temp_dir("deepphase_straight");
  auto resumed = funphase::testing::temp_dir("deepphase_resumed");
  auto full = train_deepphase(tiny_deepphase_config(10), dataset, straight, torch::kCPU, false);
  EXPECT_EQ(full.steps_done, 10);
  for (const char* f : {run_files::kConfig, run_files::kSkeletons, run_files::kLog, run_files::kCheckpoint,
                        run_files::kMetrics, "dataset_meta.json"}) {
    EXPECT_TRUE(std::filesystem::exists(straight / f)) << f;
  }
  EXPECT_EQ(RunFolder(straight).kind(), RunKind::DeepPhase);
  auto saved = load_deepphase_run_config(straight);
  EXPECT_EQ(saved.model.frames, 30);
  EXPECT_EQ(saved.model.joints, dataset.max_joints());
  EXPECT_EQ(saved.train.steps, 10);
  auto metrics = nlohmann::json::parse(read_file(straight / run_files::kMetrics));
  EXPECT_EQ(metrics["kind"], "deepphase");
  EXPECT_GT(metrics["test"]["position_error_cm"].get<double>(), 0.0);
  EXPECT_GT(metrics["val"]["windows"].get<int64_t>(), 0);

  // Five steps, "killed", then resumed to ten with the batches built ahead
  // on a second thread: same weights and log as ten straight built inline.
  train_deepphase(tiny_deepphase_config(5), dataset, resumed, torch::kCPU, false);
  auto config = load_deepphase_run_config(resumed);
  config.train.steps = 10;
  config.train.prefetch = true;
  auto result = train_deepphase(config, dataset, resumed, torch::kCPU, true);
  EXPECT_EQ(result.first_step, 5);
  EXPECT_EQ(result.steps_done, 5);
  EXPECT_EQ(result.prefetched_batches, 4);  // steps 6 to 9: the invocation's first was built in its step
  nn::DeepPhase a(saved.model), b(saved.model);
  EXPECT_EQ(load_checkpoint(straight / run_files::kCheckpoint, *a, nullptr, torch::kCPU), 10);
  EXPECT_EQ(load_checkpoint(resumed / run_files::kCheckpoint, *b, nullptr, torch::kCPU), 10);
  funphase::testing::expect_same_parameters(*a, *b);
  auto la = read_log(straight / run_files::kLog), lb = read_log(resumed / run_files::kLog);
  ASSERT_EQ(la.size(), 10u);
  ASSERT_EQ(lb.size(), 10u);
  EXPECT_NEAR(la.back()["loss"].get<double>(), lb.back()["loss"].get<double>(), 1e-6);
  std::filesystem::remove_all(straight);
  std::filesystem::remove_all(resumed);
}

class TrainedTinyPae : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new std::filesystem::path(funphase::testing::temp_dir("trained_tiny_pae"));
    auto dataset = small_dataset();
    auto config = tiny_deepphase_config(40);
    config.train.val_every = 20;
    train_deepphase(config, dataset, *dir_, torch::kCPU, false);
  }
  static void TearDownTestSuite() {
    std::filesystem::remove_all(*dir_);
    delete dir_;
  }
  static std::filesystem::path* dir_;
};
std::filesystem::path* TrainedTinyPae::dir_ = nullptr;

TEST_F(TrainedTinyPae, TrainingLowersTheLoss) {
  auto log = read_log(*dir_ / run_files::kLog);
  ASSERT_EQ(log.size(), 40u);
  EXPECT_LT(log.back()["loss"].get<double>(), 0.5 * log.front()["loss"].get<double>());
  EXPECT_TRUE(log[19].contains("val_position_cm"));
}

TEST_F(TrainedTinyPae, LoadsWithLabelAndRefusesOtherFolders) {
  auto trained = load_trained_deepphase(*dir_, torch::kCPU);
  EXPECT_EQ(trained.label(), "DeepPhase-8C");
  EXPECT_EQ(trained.step, 40);
  EXPECT_EQ(trained.window_frames(), 30);
  EXPECT_DOUBLE_EQ(trained.fps(), 30.0);
  ASSERT_EQ(trained.skeletons.size(), 1u);
  EXPECT_FALSE(trained.model->is_training());
  // The FunPhase loader names the kind instead of failing on a key.
  try {
    load_trained_model(*dir_, torch::kCPU);
    ADD_FAILURE() << "a DeepPhase run loaded as FunPhase";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("a DeepPhase run"), std::string::npos) << e.what();
  }
  auto missing = *dir_ / "nope";
  EXPECT_FALSE(RunFolder(missing).kind().has_value());
  try {
    load_trained_deepphase(missing, torch::kCPU);
    ADD_FAILURE() << "loaded a missing folder";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("nope: not a run folder"), std::string::npos) << e.what();
  }
  // A FunPhase run folder is not a DeepPhase run.
  auto funphase_dir = funphase::testing::temp_dir("not_deepphase");
  RunConfig fp;
  fp.model = nn::load_preset("tiny");
  save_run_config(funphase_dir, fp);
  EXPECT_EQ(RunFolder(funphase_dir).kind(), RunKind::Autoencoder);
  EXPECT_THROW(load_trained_deepphase(funphase_dir, torch::kCPU), Error);
  std::filesystem::remove_all(funphase_dir);
}

TEST_F(TrainedTinyPae, OneWindowClipEqualsTheNetworksReconstruction) {
  auto trained = load_trained_deepphase(*dir_, torch::kCPU);
  auto clip = data::cut(test_clip(), 0, 30);  // exactly one window
  auto out = deepphase_reconstruct_clip(trained, clip);
  ASSERT_EQ(out.num_frames(), 30);
  EXPECT_DOUBLE_EQ(out.fps, 30.0);
  EXPECT_TRUE(out.skeleton.same_topology(clip.skeleton));
  // The same window straight through the network (no blending: one window).
  data::MotionDataset one(std::vector<data::Clip>{clip}, trained.meta.options, &trained.meta);
  auto batch = data::make_batch(one, {{0, 0}}, torch::kCPU);
  torch::NoGradGuard no_grad;
  auto rec = trained.model->forward(deepphase_batch_features(batch)).reconstruction;
  auto [rot6d, root] = nn::deepphase_split_features(rec);
  auto expected = motion::sixd_to_matrix(rot6d[0]).slice(1, 1);  // non-root joints are local: no frame change
  auto got = motion::quat_to_matrix(out.rotations).slice(1, 1);
  EXPECT_TRUE(torch::allclose(got, expected, 1e-4, 1e-4));
  // Root height is untouched by the canonical turn and shift.
  auto stats = root_stats(trained.meta.stats, clip.skeleton);
  auto height = root[0].select(1, 1) * stats.std[1] + stats.mean[1];
  EXPECT_TRUE(torch::allclose(out.root_positions.select(1, 1), height, 1e-3, 1e-3));
}

TEST_F(TrainedTinyPae, WholeClipsOfAnyLengthAndRate) {
  auto trained = load_trained_deepphase(*dir_, torch::kCPU);
  auto clip = test_clip(2.5);  // 75 frames: several overlapping windows
  auto out = deepphase_reconstruct_clip(trained, clip);
  EXPECT_EQ(out.num_frames(), clip.num_frames());
  EXPECT_TRUE(torch::isfinite(out.rotations).all().item<bool>());
  // Unit quaternions (re-orthonormalised after blending).
  EXPECT_TRUE(torch::allclose(out.rotations.norm(2, -1), torch::ones({75, clip.num_joints()}), 1e-4, 1e-4));
  // The reconstructed root follows the clip's world trajectory (metres away
  // from the origin for a walk; the canonical frames were undone).
  auto err = (out.root_positions - clip.root_positions).norm(2, -1).mean().item<double>();
  auto travel = (clip.root_positions[-1] - clip.root_positions[0]).norm().item<double>();
  EXPECT_LT(err, 0.5 * travel) << "root error " << err << " cm, travel " << travel << " cm";
  // Frames 0..14 are covered by the first window alone: they are that
  // window's reconstruction, whatever follows in the clip.
  auto first = deepphase_reconstruct_clip(trained, data::cut(clip, 0, 30));
  EXPECT_TRUE(torch::allclose(out.rotations.slice(0, 0, 15).abs(), first.rotations.slice(0, 0, 15).abs(), 1e-5, 1e-5));
  EXPECT_TRUE(torch::allclose(out.root_positions.slice(0, 0, 15), first.root_positions.slice(0, 0, 15), 1e-4, 1e-4));
  // Where windows overlap the blend lies between them: no frame-to-frame
  // jump of the root beyond the clip's own step plus the windows' error.
  auto step = (out.root_positions.slice(0, 1) - out.root_positions.slice(0, 0, -1)).norm(2, -1).max().item<double>();
  auto true_step =
      (clip.root_positions.slice(0, 1) - clip.root_positions.slice(0, 0, -1)).norm(2, -1).max().item<double>();
  EXPECT_LT(step, true_step + 2 * err) << "largest root step " << step << " cm";
  // A 60 fps clip is read at the model's 30 fps.
  auto fast = data::resample(clip, 60.0);
  EXPECT_EQ(deepphase_reconstruct_clip(trained, fast).num_frames(), data::resample(fast, 30.0).num_frames());
  // Shorter than a window: edge frames repeated, length kept.
  EXPECT_EQ(deepphase_reconstruct_clip(trained, data::cut(clip, 0, 12)).num_frames(), 12);
}

TEST_F(TrainedTinyPae, ManifoldRowIsTheWindowCentredOnTheFrame) {
  auto trained = load_trained_deepphase(*dir_, torch::kCPU);
  auto clip = test_clip(2.0);  // 60 frames
  auto manifold = deepphase_phase_manifold(trained, clip, 16);
  ASSERT_EQ(manifold.sizes(), (std::vector<int64_t>{60, 16}));
  EXPECT_TRUE(torch::isfinite(manifold).all().item<bool>());
  // Frame 15 is the centre (N/2) of the window of frames 0..29: no edge repetition.
  data::MotionDataset one(std::vector<data::Clip>{data::cut(clip, 0, 30)}, trained.meta.options, &trained.meta);
  auto batch = data::make_batch(one, {{0, 0}}, torch::kCPU);
  torch::NoGradGuard no_grad;
  auto params = trained.model->phase(trained.model->encode(deepphase_batch_features(batch)));
  auto expected = nn::DeepPhaseImpl::manifold(params)[0];
  EXPECT_TRUE(torch::allclose(manifold[15], expected, 1e-4, 1e-5)) << manifold[15] << expected;
  // The JSON carries every frame.
  auto frames = deepphase_encode_frames(trained, clip);
  auto json = deepphase_frames_to_json(trained, frames);
  EXPECT_EQ(json["format"], "deepphase-phases");
  EXPECT_EQ(json["manifold"].size(), 60u);
  EXPECT_EQ(json["frequency"][0].size(), 8u);
  EXPECT_NEAR(json["manifold"][15][0].get<double>(), expected[0].item<double>(), 1e-4);
}

TEST_F(TrainedTinyPae, RefusesAnotherSkeleton) {
  auto trained = load_trained_deepphase(*dir_, torch::kCPU);
  auto clip = test_clip();
  clip.skeleton.names[1] = "Tail";
  try {
    deepphase_reconstruct_clip(trained, clip);
    ADD_FAILURE() << "reconstructed a clip of another skeleton";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("matches none of the run's training skeletons"), std::string::npos);
  }
}
