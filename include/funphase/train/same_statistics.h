// A resumed run must go on training on the data it started on. The
// autoencoder checks its dataset's saved description (data/dataset.h,
// check_same_dataset); the runs trained on what an autoencoder or a feature
// extractor makes of the clips (diffusion: encoded windows; the controller:
// per-frame features) have no dataset of their own, but they keep the
// statistics of what they trained on. Recomputed on resume from the clips
// given, those must come out the same: a changed, added or removed clip, or
// a changed autoencoder, moves them.
#pragma once

#include <string>
#include <vector>

#include <torch/types.h>

namespace funphase::train {

struct SavedStatistic {
  std::string name;   // as the message names it: "mean", "input_std"
  torch::Tensor saved;  // what the run recorded when it started
  torch::Tensor now;    // recomputed from the data of this resume; same shape
};

// Floating-point noise (another thread count or device computing the same
// sums) stays far below this share of each statistic's largest magnitude.
// What moves a statistic less goes unnoticed: one scale per statistic, so a
// small-magnitude component of it (a 6D rotation beside velocities in cm/s)
// may move by up to this share of the largest. And a diffusion run without
// the phase transform, whose raw shift wraps at ±0.5, may see a window near
// the wrap flip on another device: resume it where it started.
inline constexpr double kStatisticTolerance = 1e-4;

// Throws funphase::Error when a statistic changed shape or any element moved
// by more than kStatisticTolerance · max(1, max |saved|): "WHERE: <advice>
// (NAME[i]: saved S, now N)". `where` names the file the saved values are in.
void check_same_statistics(const std::string& where, const std::vector<SavedStatistic>& statistics,
                           const std::string& advice);

}  // namespace funphase::train
