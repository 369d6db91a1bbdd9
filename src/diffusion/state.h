// What a diffusion checkpoint holds besides the optimizer: the trained
// network and its exponential moving average (the weights sampling uses).
#pragma once

#include <torch/nn/module.h>

#include "funphase/diffusion/dit.h"

namespace funphase::diffusion::detail {

class DiffusionStateImpl : public torch::nn::Module {
 public:
  explicit DiffusionStateImpl(const DiffusionModelConfig& config)
      : model(register_module("model", DiffusionTransformer(config))),
        ema(register_module("ema", DiffusionTransformer(config))) {}
  DiffusionTransformer model;
  DiffusionTransformer ema;
};
TORCH_MODULE(DiffusionState);

}  // namespace funphase::diffusion::detail
