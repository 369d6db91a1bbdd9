// The phase known answer on the synthetic gaits for FunPhase itself (issue
// 12, docs/fidelity.md): a tiny model whose latent curves come from the
// frames (latent_from_frames: shift-equivariant), trained with the phase
// consistency term at weight 10, encodes a steady walk, jog and sneak it
// never saw with a strongest channel whose phase turns at the gait's
// frequency (its steps, twice the stride, or the stride itself) on a nearly
// circular path, and whose FFT-layer frequency says the same. With the
// Perceiver encoders (the default) no channel turns above 0.003 Hz with or
// without the term (measured, the docs' tables), so this is the recipe
// under test. It is not skipped on any LibTorch version (CI's 2.x run
// leaves the known-answer label out; `make test-torch2` runs it).
#include <cmath>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <torch/torch.h>

#include "funphase/data/loaders.h"
#include "funphase/data/sources.h"
#include "funphase/data/synthetic.h"
#include "funphase/nn/config.h"
#include "funphase/train/clip_codec.h"
#include "funphase/train/run.h"
#include "funphase/train/trainer.h"
#include "support/phase_turning.h"
#include "support/test_support.h"

using namespace funphase;

namespace {

// The turning of channel c (support/phase_turning.h), its mean amplitude
// and mean FFT-layer frequency over the same middle half of the frames.
struct Turning {
  double hz = 0.0, radius_cv = 0.0, amplitude = 0.0, fft_frequency = 0.0;
};

Turning turning(const train::PhaseTrack& track, int64_t c) {
  const auto turn = funphase::testing::phase_turning(track.shift.select(1, c), track.amplitude.select(1, c), track.fps);
  using funphase::testing::middle_half;
  return {turn.hz, turn.radius_cv, middle_half(track.amplitude.select(1, c)).mean().item<double>(),
          middle_half(track.frequency.select(1, c)).mean().item<double>()};
}

TEST(FunPhaseKnownAnswer, StrongestChannelTurnsWithTheGait) {
  train::RunConfig config;
  config.model = nn::load_preset("tiny");
  config.model.window_seconds = 2.0;  // a 0.6 Hz sneak needs more than one second to show a cycle
  config.model.latent_from_frames = true;
  config.model.latent_at_query_time = true;
  config.sources = data::resolve_sources(data::sources_from_arguments({"synthetic"}, "auto", ""));
  config.dataset.fps = 30;
  config.dataset.window_frames = 60;
  config.dataset.stride = 1;
  config.train.steps = 1200;  // at phase weight 1, 600 were too few for the jog (its strongest channel stood still)
  config.train.batch_size = 16;
  config.train.lr = 3e-3;
  config.train.warmup_steps = 50;
  config.train.val_every = 0;
  config.train.checkpoint_every = 1200;
  config.train.input_time_fraction_min = 1.0;
  config.train.speed_augment = 0.3;
  // The phase term's weight decides whether the phases turn at all, seed by
  // seed (measured, docs/fidelity.md): at 1 they turned on one of five
  // random streams (LibTorch 1.13 seeds 0-3, the 2.15 wheel's seed 0; on the
  // others, on some gaits every channel stood still or the path was
  // irregular), at 3 on four of six, at 10 on all eight tried (1.13 seeds
  // 0-4, 2.15 seeds 0-2).
  config.train.weights.phase = 10.0;
  config.train.seed = 0;
  data::MotionDataset dataset(data::load_clips("synthetic"), config.dataset);
  const auto dir = funphase::testing::temp_dir("funphase_known_answer");
  train::train_autoencoder(config, dataset, dir, torch::kCPU, false);
  auto trained = train::load_trained_model(dir, torch::kCPU);

  for (const auto& style : data::default_gait_styles()) {
    if (style.name != "walk" && style.name != "jog" && style.name != "sneak") continue;
    SCOPED_TRACE(style.name);
    // A clip of a seed no training clip has, as `funphase synth --seed 7` makes it.
    auto clip = data::synthesize_gait(style, 8.0, 30.0, 7);
    const double stride_hz = std::stod(clip.labels.at("stride_hz"));
    auto track = train::phase_track(trained, clip);
    int64_t strongest = 0;
    std::vector<Turning> channels;
    for (int64_t c = 0; c < track.shift.size(1); ++c) {
      channels.push_back(turning(track, c));
      if (channels[c].amplitude > channels[strongest].amplitude) strongest = c;
    }
    const Turning& top = channels[strongest];
    // It follows the steps, twice the stride frequency (the left and right
    // legs' half-stride offset; measured 2.000x on all three at this
    // recipe, radius CV 0.02-0.04), or the stride itself, within 5 %, on a
    // nearly circular path.
    const double ratio = top.hz / stride_hz;
    EXPECT_TRUE(std::abs(ratio / 2.0 - 1.0) < 0.05 || std::abs(ratio - 1.0) < 0.05)
        << "strongest channel " << strongest << " turns at " << top.hz << " Hz, stride " << stride_hz << " Hz";
    EXPECT_LT(top.radius_cv, 0.1) << "channel " << strongest;
    // The FFT layer's frequency (cycles per latent period, phase_layer.h; in
    // Hz over the 2-s window) names the same rhythm. It is a power-weighted
    // mean over bins, which leakage from a window's partial cycles pulls off
    // the turning rate: measured +2.5 / -4.0 / -1.5 % (walk, jog, sneak)
    // at this recipe (+2.4 / -12.7 / +4.2 % with the term at weight 1). So
    // 20 % here, far from the next rhythm (the stride, half of it).
    const double fft_hz = top.fft_frequency * 2 * M_PI / config.model.window_seconds;
    EXPECT_NEAR(fft_hz / top.hz, 1.0, 0.2) << "FFT layer " << fft_hz << " Hz, turning " << top.hz << " Hz";
  }
  std::filesystem::remove_all(dir);
}

}  // namespace
