// One model, two skeletons in one batch (issue 16's invariant): a window's
// reconstruction and its forward-kinematics positions do not change when a
// window of another skeleton shares its batch (and pads it to its joints), beyond float64 round-off.
#include <gtest/gtest.h>
#include <torch/torch.h>

#include "data/data_test_util.h"
#include "funphase/core/atomic_file.h"
#include "funphase/data/batch.h"
#include "funphase/data/loaders.h"
#include "funphase/data/synthetic.h"
#include "funphase/nn/config.h"
#include "funphase/nn/funphase_model.h"
#include "funphase/train/losses.h"
#include "funphase/train/run.h"
#include "funphase/train/trainer.h"
#include "support/test_paths.h"
#include "train/train_fixtures.h"

using namespace funphase;
using namespace funphase::train;

namespace {

nn::MotionInput in_float64(nn::MotionInput in) {
  in.rot6d = in.rot6d.to(torch::kFloat64);
  in.root = in.root.to(torch::kFloat64);
  in.times = in.times.to(torch::kFloat64);
  in.joint_codes = in.joint_codes.to(torch::kFloat64);
  return in;
}

}  // namespace

TEST(MixedSkeletons, AWindowReconstructsTheSameWhateverSharesItsBatch) {
  const auto chicken_file = funphase::testing::shared_data() / "truebones_chicken" / "Chicken_Walk.bvh";
  if (!std::filesystem::exists(chicken_file)) GTEST_SKIP() << chicken_file << " is missing";
  // The synthetic biped (21 joints) and the Truebones chicken (40 once its
  // file's root is folded in), 30 fps.
  data::SyntheticOptions s;
  s.clips_per_style = 1;
  s.seconds = 3.0;
  s.fps = 30.0;
  auto clips = data::synthetic_dataset(s);
  for (auto& c : data::load_clips(chicken_file)) clips.push_back(std::move(c));
  data::DatasetOptions d;
  d.window_frames = 30;
  d.stride = 15;
  d.fps = 30.0;
  d.val_fraction = 0;
  d.test_fraction = 0;
  data::MotionDataset dataset(std::move(clips), d);
  ASSERT_EQ(dataset.skeletons().size(), 2u);
  const auto& refs = dataset.windows(data::Split::Train);
  data::WindowRef biped{-1}, chicken{-1};
  for (const auto& r : refs) {
    const auto& sk = dataset.skeletons()[static_cast<size_t>(dataset.skeleton_index_of(r.clip))];
    if (sk.num_joints() != 21 && chicken.clip < 0) chicken = r;
    if (sk.num_joints() == 21 && biped.clip < 0) biped = r;
  }
  ASSERT_GE(biped.clip, 0);
  ASSERT_GE(chicken.clip, 0);

  nn::FunPhaseConfig config = nn::load_preset("tiny");
  config.joint_code = "heat";  // the code for sets of graphs of different sizes (supp. 7.1)
  torch::manual_seed(3);
  nn::FunPhase model(config);
  model->eval();
  model->to(torch::kFloat64);
  auto skeletons = compute_skeleton_codes(config, dataset.skeletons());
  torch::NoGradGuard no_grad;

  auto run = [&](const std::vector<data::WindowRef>& windows) {
    auto batch = data::make_batch(dataset, windows, torch::kCPU);
    auto input = in_float64(model_input(batch, skeletons));
    const int64_t T = batch.times.size(1), J = batch.rot6d.size(2);
    auto out = model->forward(input, {input.times, input.joint_codes});
    out.rot6d = out.rot6d.to(torch::kFloat32);
    out.root = out.root.to(torch::kFloat32);
    auto li = loss_inputs(batch, out, torch::arange(T, torch::kInt64), torch::arange(J, torch::kInt64), dataset);
    auto terms = funphase_loss(li, LossWeights{});
    return std::make_tuple(out, terms.pred_positions, J);
  };
  auto [alone, alone_positions, j_alone] = run({biped});
  auto [shared, shared_positions, j_shared] = run({chicken, biped});
  ASSERT_EQ(j_alone, 21);
  ASSERT_EQ(j_shared, 40);  // padded to the chicken's joints (its file's root folded in: 40)
  auto mine = [](const torch::Tensor& t) { return t[1].slice(1, 0, 21); };  // the biped's real joints
  const double rot = (mine(shared.rot6d) - alone.rot6d[0]).abs().max().item<double>();
  const double root = (shared.root[1] - alone.root[0]).abs().max().item<double>();
  const double pos = (mine(shared_positions) - alone_positions[0]).abs().max().item<double>();
  // float32 after the network (the loss path's dtype): round-off of ~1e-6 of
  // values of order 1 (rotations) and 100 (positions in cm).
  EXPECT_LT(rot, 1e-5);
  EXPECT_LT(root, 1e-5);
  EXPECT_LT(pos, 1e-3);
  // The chicken's own window is a different motion: not the biped's numbers.
  EXPECT_GT((shared.root[0] - shared.root[1]).abs().max().item<double>(), 1e-3);
}

namespace {

// Clips on test_skeleton(6) named "humans" (`humans` of them) and on
// test_skeleton(4) named "birds" (`birds`), all in the train split.
data::MotionDataset two_sources(int humans, int birds, double test_fraction = 0) {
  std::vector<data::Clip> clips;
  for (int i = 0; i < humans; ++i) {
    // The name built with += : GCC 12 in C++20 mode warns a false
    // stringop-overflow on "h" + std::to_string(i) inlined here (bug 105651).
    std::string name = "h";
    name += std::to_string(i);
    auto c = funphase::testing::walking_clip(name, 40, 6, 0.1 * i, 2.0);
    c.skeleton.name = "humans";
    clips.push_back(std::move(c));
  }
  for (int i = 0; i < birds; ++i) {
    std::string name = "b";
    name += std::to_string(i);
    auto c = funphase::testing::walking_clip(name, 40, 4, -0.2 * i, 0.5);
    c.skeleton.name = "birds";
    clips.push_back(std::move(c));
  }
  data::DatasetOptions o;
  o.window_frames = 10;
  o.stride = 2;
  o.val_fraction = 0;
  o.test_fraction = test_fraction;
  return data::MotionDataset(std::move(clips), o);
}

}  // namespace

TEST(MixedSkeletons, EverySourceGetsItsWeightsShareOfTheBatchesWhateverItsClipCount) {
  const auto dataset = two_sources(20, 1);  // 20 times the windows on humans
  const auto& refs = dataset.windows(data::Split::Train);
  const TrainingWindows balanced(dataset, refs), weighted(dataset, refs, {{"birds", 3.0}});
  ASSERT_EQ(balanced.sources(), (std::vector<std::string>{"humans", "birds"}));
  EXPECT_EQ(weighted.shares(), (std::vector<double>{0.25, 0.75}));
  std::mt19937_64 rng(11);
  auto bird_share = [&](const TrainingWindows& w) {
    int birds = 0;
    const int n = 20000;
    for (int i = 0; i < n; ++i) birds += dataset.clips()[static_cast<size_t>(w.draw(rng).clip)].skeleton.name == "birds";
    return static_cast<double>(birds) / n;
  };
  EXPECT_NEAR(bird_share(balanced), 0.5, 0.015);  // not 1/21
  EXPECT_NEAR(bird_share(weighted), 0.75, 0.015);
  EXPECT_THROW(TrainingWindows(dataset, refs, {{"birds", 0.0}}), Error);
}

TEST(MixedSkeletons, OneSourceDrawsExactlyAsUniformSamplingDid) {
  const auto dataset = two_sources(3, 0);
  const auto& refs = dataset.windows(data::Split::Train);
  const TrainingWindows windows(dataset, refs);
  std::mt19937_64 a(4), b(4);
  for (int i = 0; i < 200; ++i) {
    const auto expected = refs[std::uniform_int_distribution<size_t>(0, refs.size() - 1)(a)];
    EXPECT_EQ(windows.draw(b), expected);
  }
}

TEST(MixedSkeletons, PositionErrorsAreScaledBySkeletonSize) {
  // test_skeleton(6): longest chain 3 spine bones of |(0, 12, 1)| cm; (4): one.
  // Sizes 3L and L, mean 2L: scales 2/3 and 2. One topology: no scales.
  const auto dataset = two_sources(2, 2);
  const auto scales = skeleton_position_scales(dataset.skeletons());
  ASSERT_EQ(scales.size(), 2u);
  EXPECT_NEAR(scales[0], 2.0 / 3.0, 1e-12);
  EXPECT_NEAR(scales[1], 2.0, 1e-12);
  EXPECT_TRUE(skeleton_position_scales(two_sources(2, 0).skeletons()).empty());

  // In the loss: the FK term of a window grows with its scale squared.
  const auto& refs = dataset.windows(data::Split::Train);
  const auto batch = data::make_batch(dataset, {refs.back()}, torch::kCPU);  // a bird window
  const int64_t T = batch.times.size(1), J = batch.rot6d.size(2);
  nn::DecodeOutput wrong{batch.rot6d.clone(), batch.root_normalized + 0.1};
  auto li = loss_inputs(batch, wrong, torch::arange(T, torch::kInt64), torch::arange(J, torch::kInt64), dataset);
  ASSERT_TRUE(li.position_scale.defined());
  EXPECT_FLOAT_EQ(li.position_scale[0].item<float>(), 2.0f);
  const double scaled = funphase_loss(li).fk.item<double>();
  li.position_scale = torch::Tensor();
  EXPECT_NEAR(scaled, 4.0 * funphase_loss(li).fk.item<double>(), 1e-6 * scaled);
}

TEST(MixedSkeletons, AnUnseenSkeletonIsEncodedZeroShotWithCodesComputedForIt) {
  const auto dir = funphase::testing::temp_dir("zero_shot");
  auto config = nn::load_preset("tiny");
  config.joint_code = "heat";
  TrainedModel trained;
  trained.dir = dir;
  trained.config.model = config;
  trained.model = nn::FunPhase(config);
  trained.model->eval();
  const auto seen = funphase::testing::test_skeleton(6);
  trained.skeletons = compute_skeleton_codes(config, {seen});
  EXPECT_EQ(skeleton_for(trained, seen, "clip"), 0);
  EXPECT_THROW(match_skeleton(trained, funphase::testing::test_skeleton(5), "clip"), Error);
  EXPECT_EQ(skeleton_for(trained, funphase::testing::test_skeleton(5), "clip"), 1);
  ASSERT_EQ(trained.skeletons.size(), 2u);
  const auto expected = compute_skeleton_codes(config, {funphase::testing::test_skeleton(5)}).front().codes;
  EXPECT_TRUE(torch::equal(trained.skeletons[1].codes, expected));
  EXPECT_EQ(skeleton_for(trained, funphase::testing::test_skeleton(5), "clip"), 1);  // added once
  std::filesystem::remove_all(dir);
}

TEST(MixedSkeletons, MetricsScoreEachSourcesHeldOutClipsOnItsOwn) {
  const auto dir = funphase::testing::temp_dir("test_by_source");
  auto config = funphase::train::testing::tiny_config(2);
  config.model.joint_code = "heat";
  train_autoencoder(config, two_sources(4, 4, 0.25), dir, torch::kCPU, false);
  auto metrics = nlohmann::json::parse(funphase::read_file(dir / run_files::kMetrics));
  ASSERT_TRUE(metrics.contains("test_by_source")) << metrics.dump();
  const auto& by = metrics.at("test_by_source");
  ASSERT_EQ(by.size(), 2u);
  // One clip of four per source is held out; each source's count is its own
  // test windows (fewer than the 4 x 8 the evaluation spreads at most).
  const auto dataset = two_sources(4, 4, 0.25);
  int64_t humans = 0, birds = 0;
  for (const auto& ref : dataset.windows(data::Split::Test))
    ++(dataset.clips()[static_cast<size_t>(ref.clip)].skeleton.name == "humans" ? humans : birds);
  ASSERT_GT(humans, 0);
  ASSERT_GT(birds, 0);
  EXPECT_EQ(by.at("humans").at("windows").get<int64_t>(), std::min<int64_t>(humans, 32));
  EXPECT_EQ(by.at("birds").at("windows").get<int64_t>(), std::min<int64_t>(birds, 32));
  // With one source there is nothing to break down.
  std::filesystem::remove_all(dir);
  train_autoencoder(funphase::train::testing::tiny_config(2), two_sources(4, 0, 0.25), dir, torch::kCPU, false);
  EXPECT_FALSE(nlohmann::json::parse(funphase::read_file(dir / run_files::kMetrics)).contains("test_by_source"));
  std::filesystem::remove_all(dir);
}
