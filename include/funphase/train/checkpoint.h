// Checkpoints: model parameters, optimizer state and the step counter in one
// file, written atomically (temporary file, flush, fsync, rename), so a run
// killed at any moment keeps its previous checkpoint intact.
#pragma once

#include <cstdint>
#include <filesystem>

#include <torch/nn/module.h>
#include <torch/optim/optimizer.h>

namespace funphase::train {

// Writes model + optimizer + step to `path` atomically.
void save_checkpoint(const std::filesystem::path& path, torch::nn::Module& model,
                     torch::optim::Optimizer* optimizer, int64_t step);

// Loads into existing objects of the same architecture (parameters are
// copied in place, on the model's device). `optimizer` may be null to load
// weights only. Returns the stored step. Throws funphase::Error naming the
// file when it is missing, truncated or of another architecture.
int64_t load_checkpoint(const std::filesystem::path& path, torch::nn::Module& model,
                        torch::optim::Optimizer* optimizer, const torch::Device& device);

}  // namespace funphase::train
