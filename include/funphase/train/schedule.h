// Learning-rate schedules: linear warm-up then cosine decay (paper supp.
// 7.1; the autoencoders and the controller), or linear warm-up then a
// constant rate (the latent diffusion model, whose EMA weights are what is
// sampled).
#pragma once

#include <cstdint>

namespace funphase::train {

struct CosineSchedule {
  double base_lr = 1e-4;      // peak learning rate, reached at the end of warm-up
  double min_lr = 1e-6;       // floor of the cosine
  int64_t warmup_steps = 100; // linear ramp from base_lr/warmup_steps (step 0) to base_lr
  int64_t total_steps = 1000; // cosine reaches min_lr at this step and stays there

  // Learning rate for 0-based `step`.
  double at(int64_t step) const;
};

struct WarmupConstantSchedule {
  double base_lr = 1e-4;      // the rate after warm-up
  int64_t warmup_steps = 100; // linear ramp from base_lr/warmup_steps (step 0) to base_lr; 0: none

  // Learning rate for 0-based `step`.
  double at(int64_t step) const;
};

}  // namespace funphase::train
