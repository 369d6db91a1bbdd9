// One model, two skeletons in one batch (issue 16's invariant): a window's
// reconstruction and its forward-kinematics positions do not change when a
// window of another skeleton shares its batch (and pads it to its joints), beyond float64 round-off.
#include <gtest/gtest.h>
#include <torch/torch.h>

#include "funphase/data/batch.h"
#include "funphase/data/loaders.h"
#include "funphase/data/synthetic.h"
#include "funphase/nn/config.h"
#include "funphase/nn/funphase_model.h"
#include "funphase/train/losses.h"
#include "funphase/train/run.h"
#include "funphase/train/trainer.h"
#include "support/test_paths.h"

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
