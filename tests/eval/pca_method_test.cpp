// The PCA floor with known answers: at full rank the training windows come
// back exactly; windows in a known 2-D affine subspace are rebuilt exactly by
// 2 components and not by 1; only the training split is fitted; one floor
// per code size.
#include <cmath>
#include <string>
#include <utility>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <torch/torch.h>

#include "funphase/core/error.h"
#include "funphase/data/dataset.h"
#include "funphase/data/synthetic.h"
#include "funphase/eval/evaluation.h"
#include "funphase/eval/pca_method.h"
#include "funphase/motion/rotation.h"

namespace funphase::eval {
namespace {

using S = data::Split;

// A run as the PCA sees it: its dataset options, its split, its code size.
class Like : public Method {
 public:
  Like(std::vector<S> splits, data::DatasetOptions options, int64_t numbers = 16, std::string dir = "/runs/like")
      : splits_(std::move(splits)), options_(options), numbers_(numbers), dir_(std::move(dir)) {}
  std::string name() const override { return "Like"; }
  int64_t channels() const override { return numbers_ / 4; }
  int64_t code_numbers() const override { return numbers_; }
  const std::filesystem::path& run_dir() const override { return dir_; }
  std::vector<data::Split> split_of(const std::vector<data::Clip>& clips) const override {
    EXPECT_EQ(clips.size(), splits_.size());
    return splits_;
  }
  const data::DatasetOptions& dataset_options() const override { return options_; }
  data::Clip reconstruct(const data::Clip& clip) override { return clip; }
  nlohmann::json describe() const override { return {{"dir", dir_.string()}}; }

 private:
  std::vector<S> splits_;
  data::DatasetOptions options_;
  int64_t numbers_;
  std::filesystem::path dir_;
};

// Windows of 10 frames at 30 fps every 5 frames: the training windows of a
// clip are exactly the windows, overlapping by half, it is reconstructed
// through.
data::DatasetOptions ten_frames() {
  data::DatasetOptions o;
  o.fps = 30;
  o.window_frames = 10;
  o.stride = 5;
  return o;
}

// Largest difference of the rotation matrices, and of the root positions (cm).
double rotation_error(const data::Clip& a, const data::Clip& b) {
  return (motion::quat_to_matrix(a.rotations) - motion::quat_to_matrix(b.rotations)).abs().max().item<double>();
}
double root_error(const data::Clip& a, const data::Clip& b) {
  return (a.root_positions - b.root_positions).abs().max().item<double>();
}

// The synthetic biped standing still at the origin facing +Z, the named
// joints bent about their x axis by the given angles (rad).
data::Clip pose(const std::string& name, const std::vector<std::pair<std::string, double>>& bends) {
  data::Clip c;
  c.name = name;
  c.skeleton = data::synthetic_biped();
  c.fps = 30;
  const int64_t frames = 40, joints = c.skeleton.num_joints();
  c.rotations = torch::zeros({frames, joints, 4});
  c.rotations.select(2, 0).fill_(1.0);
  for (const auto& bend : bends) {
    const int64_t j = c.skeleton.index_of(bend.first);
    EXPECT_GE(j, 0) << bend.first;
    c.rotations.select(1, j).select(1, 0).fill_(std::cos(bend.second / 2));
    c.rotations.select(1, j).select(1, 1).fill_(std::sin(bend.second / 2));
  }
  c.root_positions = torch::zeros({frames, 3});
  c.root_positions.select(1, 1).fill_(data::synthetic_hip_height_cm());
  return c;
}

// Three walking gaits, 2 s at 30 fps (60 frames: 11 windows each).
std::vector<data::Clip> gaits() {
  const auto& styles = data::default_gait_styles();
  std::vector<data::Clip> clips;
  for (size_t i = 0; i < 3; ++i) {
    clips.push_back(data::synthesize_gait(styles[i], 2.0, 30.0, i + 1, 0.7 * static_cast<double>(i)));
    clips.back().name = "gait" + std::to_string(i);
  }
  return clips;
}

TEST(Pca, RecoversAKnownSubspace) {
  torch::manual_seed(3);
  const int64_t d = 50;
  const auto mean = torch::randn({d}, torch::kFloat64);
  const auto basis = std::get<0>(torch::linalg_qr(torch::randn({d, 2}, torch::kFloat64))).t();  // [2, d] orthonormal
  const auto spread = torch::tensor({3.0, 1.0}, torch::kFloat64);
  auto rows = [&](int64_t n) { return mean + torch::matmul(torch::randn({n, 2}, torch::kFloat64) * spread, basis); };
  const auto train = rows(30), held_out = rows(10);
  const Pca pca = fit_pca(train, 5);
  EXPECT_EQ(pca.components(), 2);  // no other direction has variance
  EXPECT_EQ(pca.samples, 30);
  EXPECT_LT((pca.reconstruct(held_out, 2) - held_out).abs().max().item<double>(), 1e-9);
  EXPECT_LT((pca.reconstruct(held_out) - held_out).abs().max().item<double>(), 1e-9);
  EXPECT_GT((pca.reconstruct(held_out, 1) - held_out).norm().item<double>(), 0.5);
  EXPECT_GT(std::abs(torch::dot(pca.basis[0], basis[0]).item<double>()), 0.95);  // the wider direction first
  EXPECT_LT((torch::matmul(pca.basis, pca.basis.t()) - torch::eye(2, torch::kFloat64)).abs().max().item<double>(),
            1e-12);
  const auto code = pca.encode(held_out, 1);
  EXPECT_EQ(code.size(0), 10);
  EXPECT_EQ(code.size(1), 1);
  EXPECT_LT((pca.decode(pca.encode(held_out)) - held_out).abs().max().item<double>(), 1e-9);
  EXPECT_NEAR(pca.explained_variance(2), 1.0, 1e-9);
  EXPECT_LT(pca.explained_variance(1), 0.99);
  // More rows than numbers: the D x D scatter matrix instead of the Gram matrix.
  const auto many = rows(120);
  const Pca wide = fit_pca(many, 5);
  EXPECT_EQ(wide.components(), 2);
  EXPECT_LT((wide.reconstruct(held_out, 2) - held_out).abs().max().item<double>(), 1e-9);
  EXPECT_THROW(fit_pca(torch::zeros({3}), 1), Error);
}

TEST(PcaMethod, FullRankReconstructsTrainingWindowsExactly) {
  const auto clips = gaits();
  const Like like({S::Train, S::Train, S::Test}, ten_frames());
  // 22 training windows of 10 x (6 x 21 + 3) = 1290 numbers: the centred ones have rank <= 21.
  const auto pca = make_pca_method(like, clips, 1290);
  EXPECT_EQ(pca->label(), "PCA-1290");
  EXPECT_EQ(pca->code_numbers(), 1290);
  // The training windows, cut as the runs cut them.
  data::DatasetOptions cut = ten_frames();
  cut.val_fraction = 0;
  cut.test_fraction = 0;
  const data::MotionDataset train({clips[0], clips[1]}, cut);
  const auto& refs = train.windows(S::Train);
  ASSERT_EQ(refs.size(), 22u);
  for (const auto& ref : refs) {
    const auto w = train.window(ref);
    const auto x = pca_window_features(w.rot6d, w.root, pca->stats());
    ASSERT_EQ(x.size(0), 1290);
    const auto& skeleton = train.clips()[static_cast<size_t>(ref.clip)].skeleton;
    EXPECT_LT((pca->reconstruct_features(x, skeleton) - x).abs().max().item<double>(), 1e-4);
  }
  // So are the whole training clips, through the same windows, blended and
  // back in world space (float32 rounding aside).
  for (size_t i = 0; i < 2; ++i) {
    const auto back = pca->reconstruct(clips[i]);
    ASSERT_EQ(back.num_frames(), clips[i].num_frames());
    EXPECT_EQ(back.name, clips[i].name);
    EXPECT_LT(rotation_error(back, clips[i]), 1e-4) << clips[i].name;
    EXPECT_LT(root_error(back, clips[i]), 1e-3) << clips[i].name;
  }
  const auto d = pca->describe();
  EXPECT_EQ(d["fitted_like"], "/runs/like");
  EXPECT_EQ(d["train_clips"], 2);
  EXPECT_EQ(d["topologies"][0]["train_windows"], 22);
  EXPECT_EQ(d["topologies"][0]["feature_numbers"], 1290);
  EXPECT_LE(d["topologies"][0]["components"].get<int64_t>(), 21);
  EXPECT_NEAR(d["topologies"][0]["explained_variance"].get<double>(), 1.0, 1e-9);
}

TEST(PcaMethod, WindowsInATwoDimensionalSubspace) {
  // The three training poses span a 2-D affine subspace of the window
  // features (each bend moves its own joint's 6 numbers only); the held-out
  // pose with both bends is the fourth corner of that parallelogram: in the
  // subspace, though never seen.
  const std::vector<data::Clip> clips{pose("rest", {}), pose("arm", {{"LeftArm", 0.8}}),
                                      pose("forearm", {{"RightForeArm", 0.4}}),
                                      pose("both", {{"LeftArm", 0.8}, {"RightForeArm", 0.4}})};
  const Like like({S::Train, S::Train, S::Train, S::Test}, ten_frames());
  const auto two = make_pca_method(like, clips, 2);
  const auto one = make_pca_method(like, clips, 1);
  for (const auto& clip : clips) {
    const auto back = two->reconstruct(clip);
    EXPECT_LT(rotation_error(back, clip), 1e-4) << clip.name;
    EXPECT_LT(root_error(back, clip), 1e-3) << clip.name;
  }
  EXPECT_GT(rotation_error(one->reconstruct(clips[3]), clips[3]), 0.05);
  EXPECT_NEAR(two->describe()["topologies"][0]["explained_variance"].get<double>(), 1.0, 1e-9);
  EXPECT_LT(one->describe()["topologies"][0]["explained_variance"].get<double>(), 0.99);
}

TEST(PcaMethod, FitsOnlyTheTrainingSplit) {
  const std::vector<data::Clip> clips{pose("rest", {}), pose("arm", {{"LeftArm", 0.8}}),
                                      pose("forearm", {{"RightForeArm", 0.4}}), pose("nod", {{"Head", 1.0}})};
  // More components than the training windows have directions.
  const Like held_out({S::Train, S::Train, S::Train, S::Test}, ten_frames());
  const auto pca = make_pca_method(held_out, clips, 16);
  for (size_t i = 0; i < 3; ++i) {
    EXPECT_LT(rotation_error(pca->reconstruct(clips[i]), clips[i]), 1e-4) << clips[i].name;
  }
  EXPECT_GT(rotation_error(pca->reconstruct(clips[3]), clips[3]), 0.3);  // the nod was never seen
  EXPECT_EQ(pca->describe()["train_clips"], 3);
  EXPECT_EQ(pca->split_of(clips), (std::vector<S>{S::Train, S::Train, S::Train, S::Test}));
  // Validation clips are held out as well.
  const Like validated({S::Train, S::Train, S::Train, S::Val}, ten_frames());
  EXPECT_GT(rotation_error(make_pca_method(validated, clips, 16)->reconstruct(clips[3]), clips[3]), 0.3);
  // With the nod in the training split it comes back.
  const Like all_train({S::Train, S::Train, S::Train, S::Train}, ten_frames());
  EXPECT_LT(rotation_error(make_pca_method(all_train, clips, 16)->reconstruct(clips[3]), clips[3]), 1e-4);
  // No training clip, no PCA.
  const Like none({S::Test, S::Test, S::Test, S::Test}, ten_frames());
  EXPECT_THROW(make_pca_method(none, clips, 4), Error);
  EXPECT_THROW(make_pca_method(held_out, clips, 0), Error);
}

TEST(PcaMethod, OneFloorPerCodeSize) {
  const auto clips = gaits();
  const std::vector<S> splits{S::Train, S::Train, S::Test};
  Like a(splits, ten_frames(), 8, "/runs/a"), b(splits, ten_frames(), 8, "/runs/b"), c(splits, ten_frames(), 32, "/runs/c");
  const auto floors = make_pca_floor({&a, &b, &c}, clips);
  ASSERT_EQ(floors.size(), 2u);
  EXPECT_EQ(floors[0]->label(), "PCA-8");
  EXPECT_EQ(floors[1]->label(), "PCA-32");
  EXPECT_EQ(floors[0]->describe()["fitted_like"], "/runs/a");
  EXPECT_EQ(floors[1]->describe()["fitted_like"], "/runs/a");  // c cuts the same windows: one fit
  const auto picked = make_pca_floor({&a, &c}, clips, {5, 3, 5});
  ASSERT_EQ(picked.size(), 2u);
  EXPECT_EQ(picked[0]->code_numbers(), 5);
  EXPECT_EQ(picked[1]->code_numbers(), 3);

  // A PCA row in the tables: its code size, no run folder, no in-betweening.
  EvalOptions options;
  options.inbetween = false;
  const auto r = evaluate({floors[0].get(), &a}, clips, {2}, options);
  ASSERT_EQ(r.reconstruction.size(), 2u);
  EXPECT_EQ(r.reconstruction[0].label, "PCA-8");
  EXPECT_EQ(r.reconstruction[0].code_numbers, 8);
  EXPECT_TRUE(std::isfinite(r.reconstruction[0].values.at("position_cm")));
  EXPECT_GT(r.reconstruction[0].values.at("position_cm"), 0.0);  // a held-out gait through 8 numbers
  const auto j = results_json(r);
  EXPECT_EQ(j["reconstruction"][0]["code_numbers"], 8);
  EXPECT_EQ(j["reconstruction"][0].count("run"), 0u);
  EXPECT_EQ(j["reconstruction"][1]["run"], "/runs/a");
}

}  // namespace
}  // namespace funphase::eval
