// A whole clip made ready to be cut into canonical windows by an autoencoder
// run (FunPhase's clip_codec.cpp, DeepPhase's deepphase_run.cpp): at the
// model's frame rate, with what every window's canonicalisation needs.
#pragma once

#include <torch/types.h>

#include "funphase/data/canonical.h"
#include "funphase/data/clip.h"
#include "funphase/data/dataset.h"
#include "funphase/train/run.h"

namespace funphase::train {

struct PreparedClip {
  data::Clip clip;          // at the model's frame rate
  torch::Tensor positions;  // [T, J, 3] FK joint positions, cm
  data::FacingJoints facing;
  RootStats root;           // the run's root normalisation for this skeleton (CPU)
};

// `clip` resampled to `fps` (kept as it is within 1e-9), its FK positions,
// facing joints and the root statistics `stats` give its skeleton.
PreparedClip prepare_clip(const data::Clip& clip, double fps, const data::NormalizationStats& stats);

}  // namespace funphase::train
