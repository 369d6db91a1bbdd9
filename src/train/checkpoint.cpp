#include "funphase/train/checkpoint.h"

#include <torch/serialize.h>
#include <torch/torch.h>

#include "funphase/core/atomic_file.h"
#include "funphase/core/error.h"

namespace funphase::train {

void save_checkpoint(const std::filesystem::path& path, torch::nn::Module& model,
                     torch::optim::Optimizer* optimizer, int64_t step) {
  torch::serialize::OutputArchive archive;
  torch::serialize::OutputArchive model_archive;
  model.save(model_archive);
  archive.write("model", model_archive);
  if (optimizer) {
    torch::serialize::OutputArchive optimizer_archive;
    optimizer->save(optimizer_archive);
    archive.write("optimizer", optimizer_archive);
  }
  archive.write("step", torch::tensor(step, torch::kInt64));
  write_file_atomically(path, [&](std::ostream& out) { archive.save_to(out); });
}

int64_t load_checkpoint(const std::filesystem::path& path, torch::nn::Module& model,
                        torch::optim::Optimizer* optimizer, const torch::Device& device) {
  if (!std::filesystem::exists(path)) throw Error(path.string() + ": checkpoint not found");
  try {
    torch::serialize::InputArchive archive;
    archive.load_from(path.string(), device);
    torch::serialize::InputArchive model_archive;
    archive.read("model", model_archive);
    model.load(model_archive);
    if (optimizer) {
      torch::serialize::InputArchive optimizer_archive;
      if (archive.try_read("optimizer", optimizer_archive)) optimizer->load(optimizer_archive);
    }
    torch::Tensor step;
    archive.read("step", step);
    return step.item<int64_t>();
  } catch (const c10::Error& e) {
    throw Error(path.string() + ": cannot load checkpoint (truncated, or another architecture): " +
                e.what_without_backtrace());
  }
}

}  // namespace funphase::train
