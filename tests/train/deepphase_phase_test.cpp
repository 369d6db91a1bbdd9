// The phase known answer on the synthetic gaits (issue 12, docs/deepphase.md):
// a PAE trained on them encodes a steady walk it never saw with channels
// whose phase turns at the walk's stride frequency (or at its steps, twice
// that), on a nearly circular path. Holds with circular padding; with
// DeepPhase's zero padding no channel's phase moves (measured, the docs'
// table), which is why the padding is a config option.
#include <cmath>

#include <gtest/gtest.h>
#include <torch/torch.h>

#include "funphase/data/loaders.h"
#include "funphase/data/sources.h"
#include "funphase/data/synthetic.h"
#include "funphase/train/deepphase_run.h"
#include "support/phase_turning.h"
#include "support/test_support.h"

using namespace funphase;

namespace {

TEST(DeepPhaseKnownAnswer, CircularPaddingTurnsAtTheStrideFrequency) {
  train::DeepPhaseRunConfig config;
  config.model = nn::load_deepphase_preset("tiny");
  config.model.padding = "circular";
  config.sources = data::resolve_sources(data::sources_from_arguments({"synthetic"}, "auto", ""));
  config.dataset.fps = 30;
  config.dataset.window_frames = 60;  // 2 s: a 0.9 Hz walk needs more than one second to show a cycle
  config.dataset.stride = 1;
  config.train.steps = 500;
  config.train.batch_size = 16;
  config.train.lr = 1e-3;
  config.train.val_every = 0;
  config.train.checkpoint_every = 500;
  config.train.seed = 0;
  data::MotionDataset dataset(data::load_clips("synthetic"), config.dataset);
  const auto dir = funphase::testing::temp_dir("deepphase_known_answer");
  train::train_deepphase(config, dataset, dir, torch::kCPU, false);
  auto trained = train::load_trained_deepphase(dir, torch::kCPU);

  // A walk of a seed no training clip has, as `funphase synth --style walk --seed 7` makes it.
  data::GaitStyle walk;
  for (const auto& s : data::default_gait_styles())
    if (s.name == "walk") walk = s;
  auto clip = data::synthesize_gait(walk, 8.0, 30.0, 7);
  const double stride_hz = std::stod(clip.labels.at("stride_hz"));
  auto frames = train::deepphase_encode_frames(trained, clip);
  int64_t at_stride = 0, at_steps = 0;
  for (int64_t c = 0; c < frames.shift.size(1); ++c) {
    const auto turn = funphase::testing::phase_turning(frames.shift.select(1, c), frames.amplitude.select(1, c), trained.fps());
    if (std::abs(turn.hz / stride_hz - 1.0) < 0.05 && turn.radius_cv < 0.1) ++at_stride;
    if (std::abs(turn.hz / (2 * stride_hz) - 1.0) < 0.05) ++at_steps;
  }
  // Measured at this recipe: one channel at 1.000x the stride (radius cv
  // 0.03), one at 0.99x, one at 2.00x; with zero padding none above 0.003 Hz.
  EXPECT_GE(at_stride, 1) << "no channel's phase turns at the stride frequency " << stride_hz << " Hz";
  EXPECT_GE(at_stride + at_steps, 2);
  std::filesystem::remove_all(dir);
}

}  // namespace
