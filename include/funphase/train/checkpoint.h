// Checkpoints: model parameters, optimizer state and the step counter in one
// file, written atomically (temporary file, flush, fsync, rename), so a run
// killed at any moment keeps its previous checkpoint intact.
#pragma once

#include <cstdint>
#include <filesystem>

#include <nlohmann/json.hpp>
#include <torch/nn/module.h>
#include <torch/optim/optimizer.h>

namespace funphase::train {

// Writes model + optimizer + step to `path` atomically. A `model_config`
// (the JSON object the model was built from; null: none) is stored with it,
// so that a config edited after training is caught where the shapes alone
// would not show it (a time code's frequencies, a graph code's kind).
void save_checkpoint(const std::filesystem::path& path, torch::nn::Module& model,
                     torch::optim::Optimizer* optimizer, int64_t step,
                     const nlohmann::json& model_config = nlohmann::json());

// Loads into existing objects of the same architecture (parameters are
// copied in place, on the model's device). `optimizer` may be null to load
// weights only. Returns the stored step. Throws funphase::Error naming the
// file when it is missing, truncated or of another architecture, and, when
// both the file and the caller have a model config, when they differ: the
// message names every key that differs with both values. Checkpoints written
// without a config (before it was stored) load unchecked.
int64_t load_checkpoint(const std::filesystem::path& path, torch::nn::Module& model,
                        torch::optim::Optimizer* optimizer, const torch::Device& device,
                        const nlohmann::json& model_config = nlohmann::json());

}  // namespace funphase::train
