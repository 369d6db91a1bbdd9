// Whole-clip coding and in-betweening with a trained tiny model: decoding at
// frames and joints, the phases file round trip, SLERP and keyframe
// enforcement.
#include "funphase/train/clip_codec.h"

#include <cmath>
#include <string>
#include <utility>
#include <vector>

#include <gtest/gtest.h>
#include <torch/torch.h>

#include "funphase/core/error.h"
#include "funphase/data/resample.h"
#include "funphase/data/synthetic.h"
#include "funphase/motion/rotation.h"
#include "funphase/train/inbetween_eval.h"
#include "funphase/train/trainer.h"
#include "support/test_support.h"
#include "train_fixtures.h"

using namespace funphase;
using namespace funphase::train;
using namespace funphase::train::testing;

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
  // Bounds on what a phases file may ask for (each alone on a good file):
  // decode would otherwise allocate frames / fps · out_fps frames.
  for (const auto& [key, value] : std::vector<std::pair<std::string, nlohmann::json>>{
           {"frames", int64_t{1} << 40}, {"frames", 30.5}, {"fps", 1e-300}, {"fps", std::nan("")},
           {"window_frames", 0}}) {
    auto bad = json;
    bad[key] = value;
    EXPECT_THROW(clip_code_from_json(bad, "phases.json"), InputError) << key << " = " << value;
  }
  auto late = json;
  late["windows"][0]["start_frame"] = json["frames"];
  EXPECT_THROW(clip_code_from_json(late, "phases.json"), InputError);
  EXPECT_THROW(decode_clip(trained, back, clip.skeleton, 1e12), Error);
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
