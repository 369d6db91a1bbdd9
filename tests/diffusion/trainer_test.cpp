// The diffusion run end to end on the synthetic gaits: run folder, exact
// resume, generation (free, long, from keyframes, body completion), the
// Function AE and no-transform variants.
#include <filesystem>
#include <fstream>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <torch/torch.h>

#include "funphase/core/atomic_file.h"
#include "funphase/core/error.h"
#include "funphase/data/synthetic.h"
#include "funphase/diffusion/generate.h"
#include "funphase/diffusion/trainer.h"
#include "funphase/train/checkpoint.h"
#include "funphase/train/trainer.h"
#include "support/test_support.h"

namespace funphase::diffusion {
namespace {
namespace fs = std::filesystem;

std::vector<data::Clip> clips() {
  data::SyntheticOptions s;
  s.clips_per_style = 2;
  s.seconds = 3.0;
  s.fps = 30.0;
  return data::synthetic_dataset(s);
}

data::DatasetOptions dataset_options() {
  data::DatasetOptions d;
  d.fps = 30;
  d.window_frames = 30;
  d.stride = 15;
  return d;
}

fs::path train_ae(const fs::path& dir, bool use_phase) {
  train::RunConfig c;
  c.model = nn::load_preset("tiny");
  c.model.use_phase = use_phase;
  c.train.steps = 3;
  c.train.batch_size = 8;
  c.train.lr = 3e-3;
  c.train.warmup_steps = 1;
  c.train.val_every = 0;
  c.train.val_windows = 4;
  c.train.checkpoint_every = 3;
  c.sources = data::resolve_sources(data::sources_from_arguments({"synthetic"}, "auto", ""));
  c.dataset = dataset_options();
  data::MotionDataset dataset(clips(), c.dataset);
  train::train_autoencoder(c, dataset, dir, torch::kCPU, false);
  return dir;
}

DiffusionRunConfig diffusion_config(const fs::path& ae, int64_t steps) {
  DiffusionRunConfig c;
  c.diffusion = load_diffusion_preset("tiny");
  c.diffusion.train.steps = steps;
  c.diffusion.train.batch_size = 8;
  c.diffusion.train.checkpoint_every = 3;
  c.diffusion.train.log_every = 1;
  c.ae_run = ae.string();
  c.sources = data::resolve_sources(data::sources_from_arguments({"synthetic"}, "auto", ""));
  return c;
}

// A skeleton-conditioned run's classes are the autoencoder's bodies by name;
// a clip is labelled with the body of its own name, else of its topology.
TEST(DiffusionLabels, SkeletonLabelsNameTheAutoencodersBodies) {
  auto biped = clips().front().skeleton;
  motion::Skeleton shorter = biped;  // another topology: the last joint gone
  shorter.names.pop_back();
  shorter.parents.pop_back();
  shorter.offsets.pop_back();
  if (shorter.end_sites.size() > shorter.names.size()) shorter.end_sites.resize(shorter.names.size());
  train::TrainedModel ae;
  ae.meta.label_values["style"] = {"walk"};
  biped.name = "humans";
  shorter.name = "bird";
  ae.skeletons = {{shorter, torch::Tensor()}, {biped, torch::Tensor()}};

  std::vector<data::Clip> data = {clips()[0], clips()[1], clips()[2]};
  data[0].skeleton.name = "humans";     // by name
  data[1].skeleton.name = "elsewhere";  // by topology
  data[2].skeleton.names[0] = "Other";  // neither: unlabelled
  auto meta = diffusion_dataset_meta(ae, kSkeletonLabel, data);
  EXPECT_EQ(meta.label_values.at("skeleton"), (std::vector<std::string>{"bird", "humans"}));
  EXPECT_EQ(meta.label_values.at("style"), (std::vector<std::string>{"walk"}));
  EXPECT_EQ(data[0].labels.at("skeleton"), "humans");
  EXPECT_EQ(data[1].labels.at("skeleton"), "humans");
  EXPECT_EQ(data[2].labels.count("skeleton"), 0u);

  std::vector<data::Clip> styled = {clips()[0]};
  auto same = diffusion_dataset_meta(ae, "style", styled);
  EXPECT_EQ(same.label_values.count("skeleton"), 0u);
  EXPECT_EQ(styled[0].labels.count("skeleton"), 0u);
}

class DiffusionRunTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    root_ = new fs::path(funphase::testing::temp_dir("diffusion_run"));
    train_ae(*root_ / "ae", true);
    auto ae = train::load_trained_model(*root_ / "ae", torch::kCPU);
    data::MotionDataset dataset(clips(), ae.meta.options, &ae.meta);
    train_diffusion(diffusion_config(*root_ / "ae", 6), ae, dataset, *root_ / "diff", torch::kCPU, false);
  }
  static void TearDownTestSuite() {
    fs::remove_all(*root_);
    delete root_;
  }
  static fs::path* root_;
};
fs::path* DiffusionRunTest::root_ = nullptr;

std::vector<torch::Tensor> checkpoint_tensors(const fs::path& file) {
  torch::serialize::InputArchive archive;
  archive.load_from(file.string());
  torch::serialize::InputArchive model;
  archive.read("model", model);
  std::vector<torch::Tensor> out;
  for (const auto& key : model.keys()) {
    torch::serialize::InputArchive sub;
    if (model.try_read(key, sub)) {
      for (const auto& k2 : sub.keys()) {
        torch::Tensor t;
        if (sub.try_read(k2, t)) out.push_back(t);
      }
    }
  }
  return out;
}

TEST_F(DiffusionRunTest, WritesTheRunFolder) {
  const auto dir = *root_ / "diff";
  for (const char* f : {"config.json", "latent_stats.json", "log.jsonl", "checkpoint.pt", "metrics.json"}) {
    EXPECT_TRUE(fs::exists(dir / f)) << f;
  }
  auto config = load_diffusion_run_config(dir);
  EXPECT_EQ(config.classes, (std::vector<std::string>{"jog", "march", "shuffle", "sneak", "walk"}));
  EXPECT_EQ(config.diffusion.model.tokens, 8);
  EXPECT_EQ(config.diffusion.model.token_dim, 4);
  EXPECT_EQ(config.diffusion.model.classes, 5);
  auto stats = load_latent_stats(dir);
  EXPECT_EQ(stats.mean.sizes(), (std::vector<int64_t>{8, 4}));
  std::ifstream log(dir / "log.jsonl");
  int lines = 0;
  for (std::string line; std::getline(log, line);) {
    auto j = nlohmann::json::parse(line);
    EXPECT_EQ(j.at("step").get<int>(), ++lines);
    EXPECT_TRUE(std::isfinite(j.at("loss").get<double>()));
  }
  EXPECT_EQ(lines, 6);
  EXPECT_THROW(load_diffusion_run_config(*root_ / "ae"), InputError);  // an autoencoder run is not a diffusion run
}

TEST_F(DiffusionRunTest, ResumesExactly) {
  const auto dir = *root_ / "resumed";
  auto ae = train::load_trained_model(*root_ / "ae", torch::kCPU);
  data::MotionDataset dataset(clips(), ae.meta.options, &ae.meta);
  train_diffusion(diffusion_config(*root_ / "ae", 3), ae, dataset, dir, torch::kCPU, false);
  auto config = load_diffusion_run_config(dir);
  config.diffusion.train.steps = 6;
  // A vocabulary other than the data's (a style renamed since) is refused:
  // resuming would remap the class indices the checkpoint learned.
  auto renamed = config;
  renamed.classes.front() = "trot";
  EXPECT_THROW(train_diffusion(renamed, ae, dataset, dir, torch::kCPU, true), Error);
  // Other clips (one gone) encode to other latents: refused, naming the
  // statistics file, before anything in the run is written.
  auto fewer = clips();
  fewer.erase(fewer.begin());
  data::MotionDataset other(std::move(fewer), ae.meta.options, &ae.meta);
  try {
    train_diffusion(config, ae, other, dir, torch::kCPU, true);
    ADD_FAILURE() << "a resume on other clips was accepted";
  } catch (const Error& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("latent_stats.json: the training windows encode to other latents"), std::string::npos) << what;
  }
  auto result = train_diffusion(config, ae, dataset, dir, torch::kCPU, true);
  EXPECT_EQ(result.first_step, 3);
  EXPECT_EQ(result.steps_done, 3);
  auto a = checkpoint_tensors(*root_ / "diff" / "checkpoint.pt");
  auto b = checkpoint_tensors(dir / "checkpoint.pt");
  ASSERT_EQ(a.size(), b.size());
  ASSERT_FALSE(a.empty());
  for (size_t i = 0; i < a.size(); ++i) EXPECT_TRUE(torch::equal(a[i], b[i])) << i;
  // The resume recorded its new total; the body is read strictly.
  EXPECT_EQ(load_diffusion_run_config(dir).diffusion.train.steps, 6);
  auto edited = nlohmann::json::parse(read_file(dir / "config.json"));
  edited["clases"] = edited["classes"];
  write_text_atomically(dir / "config.json", edited.dump());
  try {
    load_diffusion_run_config(dir);
    ADD_FAILURE() << "an unknown key was accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("config.clases: unknown key"), std::string::npos) << e.what();
  }
}

TEST_F(DiffusionRunTest, GeneratesLongMotionWindowByWindow) {
  auto run = load_diffusion_run(*root_ / "diff");
  EXPECT_EQ(run.step, 6);
  EXPECT_EQ(run.variant(), "FunPhase Diffusion");
  EXPECT_EQ(style_index(run, "march"), 1);
  try {
    style_index(run, "moonwalk");
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("unknown style 'moonwalk' (known: jog, march, shuffle, sneak, walk)"),
              std::string::npos);
  }
  GenerateRequest request;
  request.style = "jog";
  request.count = 2;
  request.seconds = 2.5;  // 75 frames: windows at 0, 15, 30, 45
  request.fps = 60;
  request.sampling.steps = 5;
  request.sampling.guidance = 2.0;
  auto motions = generate(run, request);
  ASSERT_EQ(motions.size(), 2u);
  for (const auto& m : motions) {
    EXPECT_EQ(m.code.windows.size(), 4u);
    EXPECT_EQ(m.tokens.sizes(), (std::vector<int64_t>{4, 8, 4}));
    EXPECT_EQ(m.clip.fps, 60);
    EXPECT_EQ(m.clip.num_frames(), 149);  // (75 − 1) / 30 s at 60 fps, both ends
    EXPECT_TRUE(torch::isfinite(m.clip.rotations).all().item<bool>());
    EXPECT_TRUE(torch::isfinite(m.clip.root_positions).all().item<bool>());
    EXPECT_EQ(m.clip.labels.at("style"), "jog");
    // Windows after the first sit in the canonical frame of the motion generated so far.
    EXPECT_EQ(m.code.windows[1].start_frame, 15);
  }
  EXPECT_FALSE(torch::equal(motions[0].tokens, motions[1].tokens));
  // Same seed, same motions; motion i does not depend on the count (up to
  // float rounding: batched matrix products of another size may round differently).
  EXPECT_TRUE(torch::equal(generate(run, request)[1].tokens, motions[1].tokens));
  request.count = 1;
  auto again = generate(run, request);
  EXPECT_TRUE(torch::allclose(again[0].tokens, motions[0].tokens, 1e-3, 1e-3));
  request.sampling.seed = 9;
  EXPECT_FALSE(torch::equal(generate(run, request)[0].tokens, motions[0].tokens));
  request.sampling.steps = 0;
  EXPECT_THROW(generate(run, request), Error);
}

TEST_F(DiffusionRunTest, KeyframesAndBodyCompletion) {
  auto run = load_diffusion_run(*root_ / "diff");
  auto input = data::synthesize_gait(data::default_gait_styles().front(), 2.0, 30.0, 4);
  GenerateRequest request;
  request.style = "walk";
  request.sampling.steps = 4;
  request.keyframes = &input;
  request.keyframe_every = 5;
  auto from_keys = generate(run, request);
  ASSERT_EQ(from_keys.size(), 1u);
  EXPECT_EQ(from_keys[0].clip.num_frames(), input.num_frames());
  EXPECT_TRUE(torch::isfinite(from_keys[0].clip.rotations).all().item<bool>());

  request.keyframes = nullptr;
  request.complete = &input;
  const int64_t left_leg = input.skeleton.index_of("LeftUpLeg");
  request.joints = {left_leg, input.skeleton.index_of("LeftLeg")};
  auto completed = generate(run, request)[0].clip;
  ASSERT_EQ(completed.num_frames(), input.num_frames());
  // Kept joints and the root trajectory are the input's; listed joints are generated.
  const int64_t head = input.skeleton.index_of("Head");
  EXPECT_TRUE(torch::allclose(completed.rotations.select(1, head), input.rotations.select(1, head)));
  EXPECT_TRUE(torch::allclose(completed.root_positions, input.root_positions));
  EXPECT_FALSE(torch::allclose(completed.rotations.select(1, left_leg), input.rotations.select(1, left_leg), 1e-3, 1e-3));

  std::vector<int64_t> all;
  for (int64_t j = 0; j < input.num_joints(); ++j) all.push_back(j);
  request.joints = all;
  EXPECT_THROW(generate(run, request), Error);
  request.keyframes = &input;
  EXPECT_THROW(generate(run, request), Error);  // both at once
}

TEST_F(DiffusionRunTest, FunctionAeAndNoTransformVariants) {
  train_ae(*root_ / "fae", false);
  auto fae = train::load_trained_model(*root_ / "fae", torch::kCPU);
  data::MotionDataset dataset(clips(), fae.meta.options, &fae.meta);
  train_diffusion(diffusion_config(*root_ / "fae", 2), fae, dataset, *root_ / "fdiff", torch::kCPU, false);
  auto run = load_diffusion_run(*root_ / "fdiff");
  EXPECT_EQ(run.variant(), "Function Diffusion");
  EXPECT_EQ(run.config.diffusion.model.token_dim, 16);  // the tiny preset's latent_length
  GenerateRequest request;
  request.style = "sneak";
  request.sampling.steps = 3;
  auto m = generate(run, request)[0];
  EXPECT_EQ(m.clip.num_frames(), 30);
  EXPECT_FALSE(m.code.windows[0].shift.defined());
  EXPECT_TRUE(torch::isfinite(m.clip.rotations).all().item<bool>());

  auto ae = train::load_trained_model(*root_ / "ae", torch::kCPU);
  data::MotionDataset ds(clips(), ae.meta.options, &ae.meta);
  auto config = diffusion_config(*root_ / "ae", 2);
  config.diffusion.train.phase_transform = false;
  train_diffusion(config, ae, ds, *root_ / "raw", torch::kCPU, false);
  auto raw = load_diffusion_run(*root_ / "raw");
  EXPECT_EQ(raw.variant(), "FunPhase Diffusion (no phase transform)");
  // Without the transform the statistics are those of (s, a, f, b): the
  // frequency column's mean lies inside [0, f_max].
  auto f_mean = raw.stats.mean.select(1, 2);
  EXPECT_TRUE((f_mean >= 0).all().item<bool>());
  EXPECT_TRUE((f_mean <= max_frequency(16)).all().item<bool>());
  auto r = generate(raw, request)[0];
  EXPECT_TRUE((r.code.windows[0].amplitude >= 0).all().item<bool>());
}

TEST(DiffusionRun, MissingPiecesGiveClearErrors) {
  auto dir = funphase::testing::temp_dir("diffusion_missing");
  try {
    load_diffusion_run(dir / "nope");
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("not a run folder"), std::string::npos) << e.what();
  }
  DiffusionRunConfig c;
  c.diffusion = load_diffusion_preset("tiny");
  c.ae_run = (dir / "ae").string();
  save_diffusion_run_config(dir, c);
  try {
    load_diffusion_run(dir);
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("checkpoint not found"), std::string::npos) << e.what();
  }
  fs::remove_all(dir);
}

}  // namespace
}  // namespace funphase::diffusion
