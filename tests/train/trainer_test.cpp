// The training loop and whole-clip coding on the synthetic gaits, with the
// tiny preset so each test runs in seconds.
#include "funphase/train/trainer.h"

#include <gtest/gtest.h>
#include <torch/torch.h>

#include <fstream>

#include <nlohmann/json.hpp>

#include "funphase/core/atomic_file.h"
#include "funphase/core/error.h"
#include "funphase/data/resample.h"
#include "funphase/data/synthetic.h"
#include "funphase/motion/rotation.h"
#include "funphase/train/checkpoint.h"
#include "funphase/train/clip_codec.h"
#include "funphase/train/inbetween_eval.h"
#include "support/test_support.h"

using namespace funphase;
using namespace funphase::train;

namespace {

data::MotionDataset small_dataset() {
  data::SyntheticOptions s;
  s.clips_per_style = 2;
  s.seconds = 3.0;
  s.fps = 30.0;
  data::DatasetOptions d;
  d.window_frames = 30;
  d.stride = 15;
  return data::MotionDataset(data::synthetic_dataset(s), d);
}

RunConfig tiny_config(int64_t steps) {
  RunConfig c;
  c.model = nn::load_preset("tiny");
  c.train.steps = steps;
  c.train.batch_size = 8;
  c.train.lr = 3e-3;
  c.train.warmup_steps = 5;
  c.train.val_every = 0;
  c.train.val_windows = 8;
  c.train.checkpoint_every = 5;
  c.train.log_every = 1;
  c.data_path = "synthetic";
  c.dataset.window_frames = 30;
  c.dataset.stride = 15;
  return c;
}

std::vector<nlohmann::json> read_log(const std::filesystem::path& file) {
  std::ifstream in(file);
  std::vector<nlohmann::json> lines;
  std::string line;
  while (std::getline(in, line)) lines.push_back(nlohmann::json::parse(line));
  return lines;
}

}  // namespace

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

class TrainedTinyModel : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new std::filesystem::path(funphase::testing::temp_dir("trained_tiny"));
    auto dataset = small_dataset();
    train_autoencoder(tiny_config(30), dataset, *dir_, torch::kCPU, false);
  }
  static void TearDownTestSuite() {
    std::filesystem::remove_all(*dir_);
    delete dir_;
  }
  static data::Clip test_clip() {
    data::SyntheticOptions s;
    s.clips_per_style = 1;
    s.seconds = 2.5;  // longer than one 30-frame window: several overlapping windows
    s.fps = 30.0;
    s.seed = 7;
    return data::synthetic_dataset(s).front();
  }
  static std::filesystem::path* dir_;
};
std::filesystem::path* TrainedTinyModel::dir_ = nullptr;

TEST_F(TrainedTinyModel, DecodingAtTheWindowFramesEqualsTheModelsReconstruction) {
  auto trained = load_trained_model(*dir_, torch::kCPU);
  auto clip = data::cut(test_clip(), 0, 30);  // exactly one window
  auto code = encode_clip(trained, clip);
  ASSERT_EQ(code.windows.size(), 1u);
  auto decoded = decode_clip(trained, code, clip.skeleton, clip.fps);
  ASSERT_EQ(decoded.num_frames(), 30);
  // The same window straight through the model, then back to world space.
  data::DatasetOptions d = trained.meta.options;
  data::MotionDataset one(std::vector<data::Clip>{clip}, d, &trained.meta);
  auto batch = data::make_batch(one, {{0, 0}}, torch::kCPU);
  auto input = model_input(batch, trained.skeletons);
  torch::NoGradGuard no_grad;
  auto out = trained.model->forward(input, {batch.times, input.joint_codes});
  auto expected = motion::sixd_to_matrix(out.rot6d[0]).slice(1, 1);  // non-root joints are local: no frame change
  auto got = motion::quat_to_matrix(decoded.rotations).slice(1, 1);
  EXPECT_TRUE(torch::allclose(got, expected, 1e-4, 1e-4));
}

TEST_F(TrainedTinyModel, JointSubsetDecodeEqualsTheSameJointsOfAFullDecode) {
  auto trained = load_trained_model(*dir_, torch::kCPU);
  auto clip = test_clip();
  auto code = encode_clip(trained, clip);
  EXPECT_GT(code.windows.size(), 2u);
  auto full = decode_clip(trained, code, clip.skeleton, 45.0);
  std::vector<int64_t> subset{3, 7, 12};
  auto part = decode_clip(trained, code, clip.skeleton, 45.0, subset, &clip);
  for (int64_t j : subset) {
    EXPECT_TRUE(torch::allclose(part.rotations.select(1, j), full.rotations.select(1, j), 1e-5, 1e-5)) << j;
  }
  // Joints not decoded keep the input's motion (resampled to 45 fps).
  EXPECT_FALSE(torch::allclose(part.rotations.select(1, 4), full.rotations.select(1, 4), 1e-3, 1e-3));
  EXPECT_EQ(full.num_frames(), static_cast<int64_t>(std::floor((clip.num_frames() - 1) / 30.0 * 45.0 + 1e-6)) + 1);
}

TEST_F(TrainedTinyModel, PhasesJsonRoundTripDecodesIdentically) {
  auto trained = load_trained_model(*dir_, torch::kCPU);
  auto clip = test_clip();
  auto code = encode_clip(trained, clip);
  auto manifold = phase_manifold(trained, clip);
  EXPECT_EQ(manifold.size(0), clip.num_frames());
  EXPECT_EQ(manifold.size(1), 2 * trained.config.model.channels);
  auto json = nlohmann::json::parse(clip_code_to_json(code, manifold).dump());
  auto back = clip_code_from_json(json, "phases.json");
  auto a = decode_clip(trained, code, clip.skeleton, 30.0);
  auto b = decode_clip(trained, back, clip.skeleton, 30.0);
  EXPECT_TRUE(torch::allclose(a.rotations, b.rotations, 1e-4, 1e-4));
  EXPECT_TRUE(torch::allclose(a.root_positions, b.root_positions, 1e-3, 1e-3));
  json["windows"][0]["shift"] = nlohmann::json::array({1.0});
  EXPECT_THROW(clip_code_from_json(json, "phases.json"), InputError);
}

TEST_F(TrainedTinyModel, InbetweeningSeesOnlyKeyframes) {
  auto trained = load_trained_model(*dir_, torch::kCPU);
  auto clip = test_clip();
  auto dense = encode_clip(trained, clip, 1);
  auto sparse = encode_clip(trained, clip, 5);
  ASSERT_EQ(dense.windows.size(), sparse.windows.size());
  EXPECT_FALSE(torch::allclose(dense.windows[0].latent, sparse.windows[0].latent));
  // Changing a non-keyframe frame does not change the sparse code.
  auto edited = clip;
  edited.rotations = clip.rotations.clone();
  edited.rotations[2] = edited.rotations[2] * -1.0;  // same rotations, flipped quaternion sign...
  edited.root_positions = clip.root_positions.clone();
  edited.root_positions[2][1] += 10.0;              // ...and a raised root on frame 2
  auto sparse_edit = encode_clip(trained, edited, 5);
  EXPECT_TRUE(torch::allclose(sparse.windows[0].latent, sparse_edit.windows[0].latent, 1e-5, 1e-5));
  auto dense_edit = encode_clip(trained, edited, 1);
  EXPECT_FALSE(torch::allclose(dense.windows[0].latent, dense_edit.windows[0].latent, 1e-5, 1e-5));
}

TEST(InbetweenEval, KeyframesIncludeBothEnds) {
  EXPECT_EQ(keyframes(11, 5), (std::vector<int64_t>{0, 5, 10}));
  EXPECT_EQ(keyframes(12, 5), (std::vector<int64_t>{0, 5, 10, 11}));
  EXPECT_EQ(keyframes(4, 1), (std::vector<int64_t>{0, 1, 2, 3}));
  EXPECT_THROW(keyframes(4, 0), Error);
}

TEST(InbetweenEval, SlerpIsExactOnKeyframesAndOnUniformMotion) {
  // One joint turning at a constant rate about Y, root sliding at constant speed:
  // SLERP between any keyframes reproduces every frame.
  const int64_t T = 11;
  auto angle = torch::arange(T, torch::kFloat32) * 0.1;
  auto rot = motion::matrix_to_6d(motion::rotation_about_y(angle)).view({1, T, 1, 6});
  auto root = torch::stack({torch::arange(T, torch::kFloat32) * 2.0, torch::full({T}, 90.0), torch::zeros({T})}, -1)
                  .unsqueeze(0);
  auto [r6, rr] = slerp_inbetween(rot, root, keyframes(T, 5));
  EXPECT_TRUE(torch::allclose(r6, rot, 1e-5, 1e-5));
  EXPECT_TRUE(torch::allclose(rr, root, 1e-5, 1e-5));
  // A non-uniform motion is exact on the keyframes only.
  auto bumpy = rot.clone();
  bumpy.select(1, 2).copy_(motion::matrix_to_6d(motion::rotation_about_y(torch::tensor(1.0f))).view({1, 1, 6}));
  auto [b6, br] = slerp_inbetween(bumpy, root, keyframes(T, 5));
  EXPECT_TRUE(torch::allclose(b6.select(1, 5), bumpy.select(1, 5), 1e-5, 1e-5));
  EXPECT_FALSE(torch::allclose(b6.select(1, 2), bumpy.select(1, 2), 1e-3, 1e-3));
}

TEST_F(TrainedTinyModel, InbetweenEvaluationMatchesSlerpAtDistanceOne) {
  auto trained = load_trained_model(*dir_, torch::kCPU);
  data::SyntheticOptions s;
  s.clips_per_style = 2;
  s.seconds = 3.0;
  s.fps = 30.0;
  auto rows = evaluate_inbetween(trained, data::synthetic_dataset(s), data::Split::Train, {1, 10}, 25, 16);
  ASSERT_EQ(rows.size(), 2u);
  EXPECT_EQ(rows[0].keyframe_distance, 1);
  EXPECT_GT(rows[0].windows, 0);
  EXPECT_NEAR(rows[0].slerp_position_cm, 0.0, 1e-3);  // every frame is a keyframe
  EXPECT_GT(rows[1].slerp_position_cm, 0.1);           // gaits are not linear between frames 10 apart
  EXPECT_GT(rows[0].model_position_cm, 0.0);
  EXPECT_TRUE(std::isfinite(rows[1].model_position_cm));
  // Every frame a keyframe: the enforced model is the truth.
  EXPECT_NEAR(rows[0].enforced_position_cm, 0.0, 1e-3);
  EXPECT_NEAR(rows[0].enforced_rotation_rad, 0.0, 2e-3);
}

namespace {
torch::Tensor random_6d(std::vector<int64_t> shape) {
  shape.push_back(4);
  auto q = torch::randn(shape);
  return motion::matrix_to_6d(motion::quat_to_matrix(q / q.norm(2, -1, true)));
}
}  // namespace

TEST(InbetweenEval, EnforcedKeyframesHitTheTruthAndUndoAConstantError) {
  const int64_t T = 11, J = 3;
  torch::manual_seed(3);
  auto truth = random_6d({1, T, J});
  auto truth_root = torch::randn({1, T, 3}) * 50.0;
  const auto keys = keyframes(T, 5);
  // Off by one constant rotation (left) and one root offset: exact everywhere.
  auto turn = motion::rotation_about_y(torch::tensor(0.7f));
  auto shifted = motion::matrix_to_6d(turn.matmul(motion::sixd_to_matrix(truth)));
  auto [r6, rr] = enforce_keyframes(shifted, truth_root + torch::tensor({3.0f, -2.0f, 5.0f}), truth, truth_root, keys);
  EXPECT_TRUE(torch::allclose(r6, truth, 1e-4, 1e-4));
  EXPECT_TRUE(torch::allclose(rr, truth_root, 1e-4, 1e-3));
  // Any prediction passes through the keyframes and reads only them from the truth.
  auto pred = random_6d({1, T, J});
  auto pred_root = torch::randn({1, T, 3}) * 50.0;
  auto blind = truth.clone(), blind_root = truth_root.clone();
  for (int64_t t = 0; t < T; ++t) {
    if (std::find(keys.begin(), keys.end(), t) == keys.end()) {
      blind.select(1, t).fill_(std::nan(""));
      blind_root.select(1, t).fill_(std::nan(""));
    }
  }
  auto [p6, pr] = enforce_keyframes(pred, pred_root, blind, blind_root, keys);
  for (int64_t k : keys) {
    EXPECT_TRUE(torch::allclose(motion::sixd_to_matrix(p6.select(1, k)), motion::sixd_to_matrix(truth.select(1, k)),
                                1e-4, 1e-4))
        << "keyframe " << k;
    EXPECT_TRUE(torch::allclose(pr.select(1, k), truth_root.select(1, k), 1e-4, 1e-3));
  }
  EXPECT_FALSE(torch::isnan(p6).any().item<bool>());
  // Between keyframes the model's own motion is kept, not replaced by SLERP.
  auto [s6, sr] = slerp_inbetween(truth, truth_root, keys);
  EXPECT_FALSE(torch::allclose(p6.select(1, 2), s6.select(1, 2), 1e-2, 1e-2));
}

TEST(InbetweenEval, EnforcedClipKeyframesAreTheSourceFrames) {
  data::SyntheticOptions o;
  o.clips_per_style = 1;
  o.seconds = 1.0;
  o.fps = 30.0;
  const data::Clip source = data::synthetic_dataset(o).front();
  data::Clip decoded = source;
  torch::manual_seed(5);
  auto q = source.rotations + 0.2 * torch::randn(source.rotations.sizes());
  decoded.rotations = q / q.norm(2, -1, true);
  decoded.root_positions = source.root_positions + 4.0 * torch::randn(source.root_positions.sizes());
  const auto out = enforce_clip_keyframes(decoded, source, 7);
  const int64_t T = source.num_frames();
  for (int64_t t : {int64_t{0}, int64_t{7}, int64_t{14}, int64_t{21}, int64_t{28}, T - 1}) {
    // q and -q are one rotation: compare |<q_out, q_source>| with 1.
    auto dot = (out.rotations[t] * source.rotations[t]).sum(-1).abs();
    EXPECT_TRUE(torch::allclose(dot, torch::ones_like(dot), 1e-4, 1e-4)) << "frame " << t;
    EXPECT_TRUE(torch::allclose(out.root_positions[t], source.root_positions[t], 1e-4, 1e-3)) << "frame " << t;
  }
  auto dot = (out.rotations[3] * decoded.rotations[3]).sum(-1).abs();
  EXPECT_FALSE(torch::allclose(dot, torch::ones_like(dot), 1e-3, 1e-3));  // between keyframes: corrected, not copied
  data::Clip shorter = decoded;
  shorter.rotations = decoded.rotations.slice(0, 0, T - 1);
  shorter.root_positions = decoded.root_positions.slice(0, 0, T - 1);
  EXPECT_THROW(enforce_clip_keyframes(shorter, source, 7), Error);
}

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
  c.data_path = "synthetic";
  c.train.speed_augment = 0.2;
  save_run_config(dir, c);
  EXPECT_EQ(load_run_config(dir).train.steps, c.train.steps);
  EXPECT_EQ(load_run_config(dir).train.speed_augment, 0.2);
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

TEST(Trainer, TrainingWindowsArePlayedAtSpeedsInsideTheirRangeAndClip) {
  const auto dataset = small_dataset();
  const auto& refs = dataset.windows(data::Split::Train);
  TrainOptions opt;
  opt.batch_size = 200;
  std::mt19937_64 plain_rng(3), augmented_rng(3);
  const auto plain = draw_training_windows(dataset, refs, opt, plain_rng);
  for (const auto& r : plain) EXPECT_EQ(r.speed, 1.0);
  opt.speed_augment = 0.3;
  const auto augmented = draw_training_windows(dataset, refs, opt, augmented_rng);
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
