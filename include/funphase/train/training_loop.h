// Pieces every training loop of the project shares (autoencoders, diffusion,
// controller): per-step random generators for exact resume, index sampling,
// evenly spread evaluation subsets and log truncation on resume.
#pragma once

#include <cstdint>
#include <filesystem>
#include <random>
#include <vector>

#include <torch/types.h>

#include "funphase/data/dataset.h"

namespace funphase::train {

// A generator for step `step` of a run seeded with `seed`: the same
// (seed, step) always draws the same, so a resumed run draws exactly what
// the uninterrupted run would have drawn.
std::mt19937_64 step_rng(uint64_t seed, int64_t step);

// `count` sorted distinct indices of [0, n) as an int64 tensor [count]
// (0 <= count <= n).
torch::Tensor sample_sorted(std::mt19937_64& rng, int64_t n, int64_t count);

// Frames the encoder sees in one step of input subsampling: a sorted random
// subset of [0, frames) holding round(u·frames) frames, u ~ U[min_fraction, 1],
// and never fewer than min(2, frames). min_fraction >= 1 gives every frame
// (and draws nothing from `rng`).
torch::Tensor sample_input_frames(std::mt19937_64& rng, int64_t frames, double min_fraction);

// The dataset's training windows; throws funphase::Error when there are none
// ("every train clip is shorter than N frames", the window).
const std::vector<data::WindowRef>& training_windows(const data::MotionDataset& dataset);

// At most `count` elements of `refs`, evenly spread (all when fewer).
std::vector<data::WindowRef> spread(const std::vector<data::WindowRef>& refs, int64_t count);

// Keeps the lines of the log.jsonl at `log` whose "step" is <= `steps_done`
// (the checkpoint's step) and drops the rest, including a line cut by a kill
// mid-write. Nothing happens when the file does not exist.
void truncate_log(const std::filesystem::path& log, int64_t steps_done);

}  // namespace funphase::train
