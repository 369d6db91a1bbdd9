// The training loop on the synthetic gaits: overfitting, the run folder and
// exact resume, reporting, the phase-consistency term, refusals, and the
// windows it draws. The tiny preset, so each test runs in seconds.
#include "funphase/train/trainer.h"

#include <functional>

#include <gtest/gtest.h>
#include <torch/torch.h>

#include <nlohmann/json.hpp>

#include "funphase/core/atomic_file.h"
#include "funphase/core/error.h"
#include "funphase/data/batch.h"
#include "funphase/train/checkpoint.h"
#include "support/test_support.h"
#include "train_fixtures.h"

using namespace funphase;
using namespace funphase::train;
using namespace funphase::train::testing;

TEST(Trainer, OverfitsOneBatchWithThePaperLoss) {
  torch::manual_seed(0);
  auto dataset = small_dataset();
  auto config = tiny_config(1);
  nn::FunPhase model(config.model);
  auto skeletons = compute_skeleton_codes(config.model, dataset.skeletons());
  std::vector<data::WindowRef> refs(dataset.windows(data::Split::Train).begin(),
                                    dataset.windows(data::Split::Train).begin() + 4);
  auto batch = data::make_batch(dataset, refs, torch::kCPU);
  auto input = model_input(batch, skeletons);
  const int64_t T = batch.times.size(1), J = batch.rot6d.size(2);
  auto frames = torch::arange(T, torch::kInt64), joints = torch::arange(J, torch::kInt64);
  torch::optim::Adam opt(model->parameters(), torch::optim::AdamOptions(3e-3));
  double first = 0, last = 0;
  for (int step = 0; step < 300; ++step) {
    auto out = model->forward(input, {batch.times, input.joint_codes});
    auto terms = funphase_loss(loss_inputs(batch, out, frames, joints, dataset));
    if (step == 0) first = terms.total.item<double>();
    last = terms.total.item<double>();
    opt.zero_grad();
    terms.total.backward();
    opt.step();
  }
  EXPECT_LT(last, first / 10.0) << "first " << first << " last " << last;
}

TEST(Trainer, WritesTheRunFolderAndResumesExactly) {
  auto dataset = small_dataset();
  // On frames and between them (continuous query times draw more per step).
  for (bool continuous : {false, true}) {
    SCOPED_TRACE(continuous ? "continuous query times" : "queries on frames");
    auto config_of = [&](int64_t steps) {
      auto c = tiny_config(steps);
      c.train.continuous_query_times = continuous;
      return c;
    };
    auto straight = funphase::testing::temp_dir("train_straight");
    auto resumed = funphase::testing::temp_dir("train_resumed");
    train_autoencoder(config_of(10), dataset, straight, torch::kCPU, false);
    for (const char* f : {run_files::kConfig, run_files::kSkeletons, run_files::kLog, run_files::kCheckpoint,
                          "dataset_meta.json"}) {
      EXPECT_TRUE(std::filesystem::exists(straight / f)) << f;
    }
    // Five steps, "killed", then resumed to ten: same weights and log as ten straight.
    train_autoencoder(config_of(5), dataset, resumed, torch::kCPU, false);
    auto config = load_run_config(resumed);
    EXPECT_EQ(config.train.continuous_query_times, continuous);
    config.train.steps = 10;
    auto result = train_autoencoder(config, dataset, resumed, torch::kCPU, true);
    EXPECT_EQ(result.first_step, 5);
    EXPECT_EQ(result.steps_done, 5);

    nn::FunPhase a(config_of(10).model), b(config_of(10).model);
    EXPECT_EQ(load_checkpoint(straight / run_files::kCheckpoint, *a, nullptr, torch::kCPU), 10);
    EXPECT_EQ(load_checkpoint(resumed / run_files::kCheckpoint, *b, nullptr, torch::kCPU), 10);
    funphase::testing::expect_same_parameters(*a, *b);
    auto la = read_log(straight / run_files::kLog), lb = read_log(resumed / run_files::kLog);
    ASSERT_EQ(la.size(), 10u);
    ASSERT_EQ(lb.size(), 10u);
    EXPECT_NEAR(la.back()["loss"].get<double>(), lb.back()["loss"].get<double>(), 1e-5);
    std::filesystem::remove_all(straight);
    std::filesystem::remove_all(resumed);
  }
}

TEST(Trainer, InitStartsFromTheParentRunsWeightsAndRecordsIt) {
  auto dataset = small_dataset();
  const auto parent = funphase::testing::temp_dir("init_parent");
  const auto child = funphase::testing::temp_dir("init_child");
  const auto scratch = funphase::testing::temp_dir("init_scratch");
  train_autoencoder(tiny_config(10), dataset, parent, torch::kCPU, false);
  // One step at a learning rate too small to move anything: the child holds
  // the parent's weights; the same step from scratch holds fresh ones.
  auto config = tiny_config(1);
  config.train.lr = 1e-12;
  config.train.min_lr = 0;
  config.train.seed = 7;  // another initialisation than the parent's
  train_autoencoder(config, dataset, scratch, torch::kCPU, false);
  config.init_run = parent.string();
  config.init_fingerprint = run_fingerprint(parent);
  train_autoencoder(config, dataset, child, torch::kCPU, false);
  nn::FunPhase p(config.model), c(config.model), f(config.model);
  load_checkpoint(parent / run_files::kCheckpoint, *p, nullptr, torch::kCPU);
  load_checkpoint(child / run_files::kCheckpoint, *c, nullptr, torch::kCPU);
  load_checkpoint(scratch / run_files::kCheckpoint, *f, nullptr, torch::kCPU);
  funphase::testing::expect_same_parameters(*p, *c);
  double apart = 0;
  for (size_t i = 0; i < p->parameters().size(); ++i)
    apart = std::max(apart, (p->parameters()[i] - f->parameters()[i]).abs().max().item<double>());
  EXPECT_GT(apart, 1e-3);
  const auto recorded = load_run_config(child);
  EXPECT_EQ(recorded.init_run, parent.string());
  EXPECT_EQ(recorded.init_fingerprint, run_fingerprint(parent));
  for (const auto& d : {parent, child, scratch}) std::filesystem::remove_all(d);
}

TEST(Trainer, Bf16AutocastTrainsCloseToFp32AndIsRecorded) {
  auto dataset = small_dataset();
  auto run = [&](const std::string& precision, const std::filesystem::path& dir) {
    auto c = tiny_config(20);
    c.train.precision = precision;
    train_autoencoder(c, dataset, dir, torch::kCPU, false);
    nn::FunPhase m(c.model);
    load_checkpoint(dir / run_files::kCheckpoint, *m, nullptr, torch::kCPU);
    return std::make_pair(m, read_log(dir / run_files::kLog));
  };
  auto d32 = funphase::testing::temp_dir("train_fp32"), d16 = funphase::testing::temp_dir("train_bf16");
  auto [m32, log32] = run("fp32", d32);
  auto [m16, log16] = run("bf16", d16);
  EXPECT_EQ(load_run_config(d16).train.precision, "bf16");
  // Autocast is on (the weights differ), and its forward pass is float32's
  // to about 1 %: the first step's loss (the same batch and initial weights)
  // within 3 % (measured 0.9 %: 18.27 against 18.11). After that training is
  // chaotic: the 20th loss moved from 7.56 to 8.27 between two float32 runs
  // on 2 threads, and bf16's ends 10-40 % away depending on the CPU's bf16
  // kernels (oneDNN picks them by CPU). So of the whole run only learning is
  // asked: well below its first loss, every weight finite.
  double largest = 0;
  auto p32 = m32->parameters(), p16 = m16->parameters();
  for (size_t i = 0; i < p32.size(); ++i) {
    EXPECT_TRUE(torch::isfinite(p16[i]).all().item<bool>());
    largest = std::max(largest, (p32[i] - p16[i]).abs().max().item<double>());
  }
  EXPECT_GT(largest, 0.0) << "bf16 changed nothing: autocast was not on";
  const double first32 = log32.front()["loss"].get<double>(), first16 = log16.front()["loss"].get<double>();
  EXPECT_NEAR(first16, first32, 0.03 * first32) << "first step: fp32 " << first32 << ", bf16 " << first16;
  EXPECT_LT(log16.back()["loss"].get<double>(), 0.7 * first16) << "bf16 did not learn";
  auto bad = tiny_config(2);
  bad.train.precision = "fp16";
  EXPECT_THROW(validate(bad.train), Error);
  std::filesystem::remove_all(d32);
  std::filesystem::remove_all(d16);
}

TEST(Trainer, ReportsThroughTheCallersCallbacksAndPrintsNothing) {
  auto dataset = small_dataset();
  auto dir = funphase::testing::temp_dir("train_reporting");
  std::vector<std::string> notes;
  std::vector<int64_t> steps;
  bool finished = false;
  Reporting reporting;
  reporting.note = [&](const std::string& line) { notes.push_back(line); };
  reporting.progress = [&](const StepReport& r) {
    if (r.finished) finished = true;
    else steps.push_back(r.step);
  };
  ::testing::internal::CaptureStderr();
  train_autoencoder(tiny_config(3), dataset, dir, torch::kCPU, false, reporting);
  const std::string printed = ::testing::internal::GetCapturedStderr();
  EXPECT_EQ(printed, "") << "the library printed instead of reporting";
  ASSERT_EQ(notes.size(), 1u);
  EXPECT_NE(notes[0].find("parameters"), std::string::npos) << notes[0];
  EXPECT_NE(notes[0].find("from scratch"), std::string::npos) << notes[0];
  EXPECT_EQ(steps, (std::vector<int64_t>{0, 1, 2}));
  EXPECT_TRUE(finished);
  std::filesystem::remove_all(dir);
}

TEST(Trainer, PhaseConsistencyIsLoggedAndResumesExactly) {
  auto dataset = small_dataset();
  auto config_of = [](int64_t steps) {
    auto c = tiny_config(steps);
    c.train.weights.phase = 1.0;
    return c;
  };
  auto straight = funphase::testing::temp_dir("train_phase_straight");
  auto resumed = funphase::testing::temp_dir("train_phase_resumed");
  train_autoencoder(config_of(4), dataset, straight, torch::kCPU, false);
  auto log = read_log(straight / run_files::kLog);
  ASSERT_EQ(log.size(), 4u);
  ASSERT_TRUE(log.back().contains("phase")) << log.back().dump();
  const double phase = log.back()["phase"].get<double>();
  EXPECT_TRUE(phase >= 0 && phase <= 2) << phase;
  EXPECT_EQ(load_run_config(straight).train.weights.phase, 1.0);
  // The second window is drawn from the step's generator: a resumed run
  // draws what the uninterrupted one drew.
  train_autoencoder(config_of(2), dataset, resumed, torch::kCPU, false);
  auto config = load_run_config(resumed);
  config.train.steps = 4;
  train_autoencoder(config, dataset, resumed, torch::kCPU, true);
  nn::FunPhase a(config_of(4).model), b(config_of(4).model);
  load_checkpoint(straight / run_files::kCheckpoint, *a, nullptr, torch::kCPU);
  load_checkpoint(resumed / run_files::kCheckpoint, *b, nullptr, torch::kCPU);
  funphase::testing::expect_same_parameters(*a, *b);
  std::filesystem::remove_all(straight);
  std::filesystem::remove_all(resumed);
}

// Dropout's masks come from torch's generator, seeded from the step's
// sampler after its windows and queries are drawn: a resumed run trains what
// the uninterrupted one did, and a run without dropout trains on the same
// windows, so the weights differ by the masks alone.
TEST(Trainer, DropoutIsRecordedAndResumesExactly) {
  auto dataset = small_dataset();
  auto config_of = [](int64_t steps, double dropout) {
    auto c = tiny_config(steps);
    c.train.dropout = dropout;
    return c;
  };
  auto straight = funphase::testing::temp_dir("train_dropout_straight");
  auto resumed = funphase::testing::temp_dir("train_dropout_resumed");
  auto plain = funphase::testing::temp_dir("train_dropout_none");
  std::vector<std::string> notes;
  Reporting reporting;
  reporting.quiet = true;
  reporting.note = [&](const std::string& line) { notes.push_back(line); };
  train_autoencoder(config_of(4, 0.2), dataset, straight, torch::kCPU, false, reporting);
  EXPECT_EQ(load_run_config(straight).train.dropout, 0.2);
  // The tiny preset: (1 + encoder_depth) x 2 encoder blocks and 2 decoder blocks.
  EXPECT_NE(std::find(notes.begin(), notes.end(), "residual dropout 0.2 in 6 transformer blocks"), notes.end());
  train_autoencoder(config_of(2, 0.2), dataset, resumed, torch::kCPU, false);
  auto config = load_run_config(resumed);
  config.train.steps = 4;
  train_autoencoder(config, dataset, resumed, torch::kCPU, true);
  train_autoencoder(config_of(4, 0), dataset, plain, torch::kCPU, false);
  nn::FunPhase a(config_of(4, 0).model), b(config_of(4, 0).model), none(config_of(4, 0).model);
  load_checkpoint(straight / run_files::kCheckpoint, *a, nullptr, torch::kCPU);
  load_checkpoint(resumed / run_files::kCheckpoint, *b, nullptr, torch::kCPU);
  load_checkpoint(plain / run_files::kCheckpoint, *none, nullptr, torch::kCPU);
  funphase::testing::expect_same_parameters(*a, *b);
  double largest = 0;
  for (const auto& p : a->named_parameters())
    largest = std::max(largest, (p.value() - none->named_parameters()[p.key()]).abs().max().item<double>());
  EXPECT_GT(largest, 1e-6) << "dropout 0.2 trained the same weights as none";
  for (const auto& dir : {straight, resumed, plain}) std::filesystem::remove_all(dir);
}

TEST(Trainer, PrefetchedBatchesTrainTheSameWeightsAndAreNotRecorded) {
  auto dataset = small_dataset();
  auto config_of = [](int64_t steps, bool prefetch) {
    auto c = tiny_config(steps);
    c.train.speed_augment = 0.2;  // every draw a step makes: windows, speeds, mirrors,
    c.train.mirror_augment = 0.5;  // queries, input frames, dropout masks, the phase term's moved windows
    c.train.dropout = 0.1;
    c.train.weights.phase = 1.0;
    c.train.prefetch = prefetch;
    c.train.val_every = 2;  // the next batch is built while validation runs
    return c;
  };
  auto inline_dir = funphase::testing::temp_dir("train_prefetch_off");
  auto ahead_dir = funphase::testing::temp_dir("train_prefetch_on");
  auto resumed_dir = funphase::testing::temp_dir("train_prefetch_resumed");
  EXPECT_EQ(train_autoencoder(config_of(5, false), dataset, inline_dir, torch::kCPU, false).prefetched_batches, 0);
  EXPECT_EQ(train_autoencoder(config_of(5, true), dataset, ahead_dir, torch::kCPU, false).prefetched_batches,
            4);  // every step's but the first
  train_autoencoder(config_of(3, true), dataset, resumed_dir, torch::kCPU, false);
  auto config = load_run_config(resumed_dir);
  EXPECT_FALSE(config.train.prefetch);  // a speed setting, not part of the run
  EXPECT_FALSE(read_run_json(resumed_dir / run_files::kConfig)["train"].contains("prefetch"));
  config.train.steps = 5;
  config.train.prefetch = true;
  EXPECT_EQ(train_autoencoder(config, dataset, resumed_dir, torch::kCPU, true).prefetched_batches, 1);  // step 4's
  nn::FunPhase a(config.model), b(config.model), c(config.model);
  load_checkpoint(inline_dir / run_files::kCheckpoint, *a, nullptr, torch::kCPU);
  load_checkpoint(ahead_dir / run_files::kCheckpoint, *b, nullptr, torch::kCPU);
  load_checkpoint(resumed_dir / run_files::kCheckpoint, *c, nullptr, torch::kCPU);
  funphase::testing::expect_same_parameters(*a, *b);  // bit for bit
  funphase::testing::expect_same_parameters(*a, *c);
  for (const auto& dir : {inline_dir, ahead_dir, resumed_dir}) std::filesystem::remove_all(dir);
}

TEST(Trainer, RefusesACheckpointWhoseModelConfigWasEditedSince) {
  auto dataset = small_dataset();
  auto dir = funphase::testing::temp_dir("train_edited_config");
  train_autoencoder(tiny_config(2), dataset, dir, torch::kCPU, false);
  EXPECT_NO_THROW(load_trained_model(dir, torch::kCPU));
  // A change that leaves every tensor's shape as it was: the time code's
  // highest frequency. The weights would load and decode wrongly.
  auto config = read_run_json(dir / run_files::kConfig);
  const double trained = config["model"]["time_max_freq"].get<double>();
  config["model"]["time_max_freq"] = trained / 2;
  write_text_atomically(dir / run_files::kConfig, config.dump(2));
  const std::string message = funphase::testing::error_message([&] { load_trained_model(dir, torch::kCPU); });
  EXPECT_NE(message.find("another model config"), std::string::npos) << message;
  EXPECT_NE(message.find("time_max_freq: " + nlohmann::json(trained).dump() + " in the checkpoint, " +
                         nlohmann::json(trained / 2).dump() + " now"),
            std::string::npos)
      << message;
  // Resuming it is refused the same way.
  auto edited = load_run_config(dir);
  edited.train.steps = 3;
  const std::string resume = funphase::testing::error_message(
      [&] { train_autoencoder(edited, dataset, dir, torch::kCPU, true); });
  EXPECT_NE(resume.find("time_max_freq"), std::string::npos) << resume;
  std::filesystem::remove_all(dir);
}

TEST(Trainer, RefusesTimeCodesAboveHalfTheNyquistRate) {
  auto dataset = small_dataset();  // 30 fps: at most 7.5 Hz
  auto config = tiny_config(1);
  config.model.time_max_freq = 10.0;
  auto dir = funphase::testing::temp_dir("train_nyquist");
  try {
    train_autoencoder(config, dataset, dir, torch::kCPU, false);
    ADD_FAILURE() << "trained with a 10 Hz time code at 30 fps";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("half the Nyquist rate"), std::string::npos) << e.what();
  }
  EXPECT_FALSE(std::filesystem::exists(dir / run_files::kCheckpoint));
  config.model.time_max_freq = 7.5;  // exactly half: allowed
  EXPECT_NO_THROW(train_autoencoder(config, dataset, dir, torch::kCPU, false));
  std::filesystem::remove_all(dir);
}

TEST(Trainer, RefusesLatentAxisTimesOverAnotherWindowLength) {
  // latent_time_queries reads the curves at n·window_seconds/N: windows of
  // another length would put those times somewhere else in the window.
  auto dataset = small_dataset();
  const double seconds = static_cast<double>(dataset.options().window_frames) / dataset.clips().front().fps;
  auto config = tiny_config(1);
  config.model.latent_time_queries = true;
  config.model.window_seconds = 2 * seconds;
  auto dir = funphase::testing::temp_dir("train_axis_window");
  try {
    train_autoencoder(config, dataset, dir, torch::kCPU, false);
    ADD_FAILURE() << "trained latent axis times over " << 2 * seconds << " s on " << seconds << " s windows";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("latent axis"), std::string::npos) << e.what();
  }
  EXPECT_FALSE(std::filesystem::exists(dir / run_files::kCheckpoint));
  config.model.window_seconds = seconds;
  EXPECT_NO_THROW(train_autoencoder(config, dataset, dir, torch::kCPU, false));
  std::filesystem::remove_all(dir);
}

namespace {

// `batch` training windows drawn twice from one seed: as recorded, and with
// the augmentation `augment` sets.
std::pair<std::vector<data::WindowRef>, std::vector<data::WindowRef>> draw_twice(
    const data::MotionDataset& dataset, int64_t batch, uint64_t seed, const std::function<void(TrainOptions&)>& augment) {
  const auto& refs = dataset.windows(data::Split::Train);
  TrainOptions opt;
  opt.batch_size = batch;
  std::mt19937_64 plain_rng(seed), augmented_rng(seed);
  auto plain = draw_training_windows(dataset, refs, opt, plain_rng);
  augment(opt);
  return {plain, draw_training_windows(dataset, refs, opt, augmented_rng)};
}

}  // namespace

TEST(Trainer, MirrorAugmentMirrorsAboutItsShareOfTheSameWindows) {
  const auto dataset = small_dataset();
  TrainOptions opt;
  opt.mirror_augment = 0.5;
  EXPECT_NE(check_mirroring(opt, dataset).find("mirror images of 50% of the training windows"),
            std::string::npos);  // the synthetic bipeds name their sides
  const auto [plain, drawn] = draw_twice(dataset, 400, 5, [](TrainOptions& o) { o.mirror_augment = 0.5; });
  for (const auto& r : plain) EXPECT_FALSE(r.mirrored);
  ASSERT_EQ(drawn.size(), plain.size());
  int mirrored = 0;
  for (size_t i = 0; i < drawn.size(); ++i) {
    EXPECT_EQ(drawn[i].clip, plain[i].clip);  // the same windows, then a coin each
    EXPECT_EQ(drawn[i].start, plain[i].start);
    mirrored += drawn[i].mirrored;
  }
  EXPECT_GT(mirrored, 150);  // 400 fair coins: 200 +- 10
  EXPECT_LT(mirrored, 250);
  EXPECT_NO_THROW(data::make_batch(dataset, drawn, torch::kCPU));
}

TEST(Trainer, MirrorAugmentRefusesASkeletonWhoseJointsDoNotSayTheirSide) {
  auto clips = small_dataset().clips();
  for (auto& clip : clips)
    for (auto& name : clip.skeleton.names) {  // LeftFoot -> AFoot, RightFoot -> BFoot
      if (name.rfind("Left", 0) == 0) name = "A" + name.substr(4);
      if (name.rfind("Right", 0) == 0) name = "B" + name.substr(5);
    }
  data::DatasetOptions options;
  options.window_frames = 30;
  const data::MotionDataset sideless(clips, options);
  TrainOptions opt;
  EXPECT_EQ(check_mirroring(opt, sideless), "");  // off: nothing to check
  opt.mirror_augment = 0.5;
  EXPECT_NE(funphase::testing::error_message([&] { check_mirroring(opt, sideless); }).find("no joint name says its side"),
            std::string::npos);
}

TEST(Trainer, TrainingWindowsArePlayedAtSpeedsInsideTheirRangeAndClip) {
  const auto dataset = small_dataset();
  const auto [plain, augmented] = draw_twice(dataset, 200, 3, [](TrainOptions& o) { o.speed_augment = 0.3; });
  for (const auto& r : plain) EXPECT_EQ(r.speed, 1.0);
  ASSERT_EQ(augmented.size(), plain.size());
  const int64_t span = dataset.options().window_frames - 1;
  double lowest = 2, highest = 0;
  for (size_t i = 0; i < augmented.size(); ++i) {
    const auto& r = augmented[i];
    EXPECT_EQ(r.clip, plain[i].clip);  // the same windows, then a speed each
    EXPECT_GE(r.speed, 0.7);
    EXPECT_LE(r.speed, 1.3);
    EXPECT_LE(r.start + span * r.speed, dataset.clips()[r.clip].num_frames() - 1 + 1e-9);
    EXPECT_NO_THROW(dataset.window(r));
    lowest = std::min(lowest, r.speed);
    highest = std::max(highest, r.speed);
  }
  EXPECT_LT(lowest, 0.8);  // 200 draws cover the range
  EXPECT_GT(highest, 1.2);
}
