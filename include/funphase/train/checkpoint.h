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

// Writes the model's weights alone to weights_path(path) (see save_weights),
// then model + optimizer + step to `path`, each atomically. A `model_config`
// (the JSON object the model was built from; null: none) is stored with
// both, so that a config edited after training is caught where the shapes
// alone would not show it (a time code's frequencies, a graph code's kind).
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

// The portable weights beside a checkpoint: its path with the extension
// .safetensors (checkpoint.pt -> checkpoint.safetensors).
std::filesystem::path weights_path(const std::filesystem::path& checkpoint);

// Every parameter and buffer of `model` under its name (the names
// named_parameters() gives, "joint_encoder.layers.0.attention.to_query.weight"),
// in the safetensors layout (runtime/safetensors.h), with metadata format
// "funphase-weights", format_version, step and model_config. Any LibTorch
// version reads it, and so does Python (bench/python_peer, safetensors):
// LibTorch's own archives promise neither. Written atomically.
void save_weights(const std::filesystem::path& path, const torch::nn::Module& model, int64_t step,
                  const nlohmann::json& model_config = nlohmann::json());

// Loads weights written by save_weights into `model` (on its device), strictly:
// every parameter and buffer must be there with its shape and dtype, and the
// file may hold nothing else; a stored model_config must equal `model_config`
// when both are given. Returns the stored step. Throws funphase::Error naming
// the file and the tensor or config key.
int64_t load_weights(const std::filesystem::path& path, torch::nn::Module& model,
                     const nlohmann::json& model_config = nlohmann::json());

// The weights of a trained run for inference: weights_path(checkpoint) when
// it exists, else the checkpoint itself (runs written before the weights
// file). Returns the step they were saved at.
int64_t load_inference_weights(const std::filesystem::path& checkpoint, torch::nn::Module& model,
                               const torch::Device& device, const nlohmann::json& model_config = nlohmann::json());

}  // namespace funphase::train
