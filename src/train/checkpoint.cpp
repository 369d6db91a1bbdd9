#include "funphase/train/checkpoint.h"

#include <set>
#include <string>

#include <torch/serialize.h>
#include <torch/torch.h>

#include "funphase/core/atomic_file.h"
#include "funphase/core/error.h"

namespace funphase::train {
namespace {

// Version 1: model, optimizer, step and this number. Files without it
// (written before it existed) read as version 0, which has the same layout.
constexpr int64_t kFormatVersion = 1;

std::string shape_text(c10::IntArrayRef sizes) {
  std::string out = "[";
  for (size_t i = 0; i < sizes.size(); ++i) out += (i ? ", " : "") + std::to_string(sizes[i]);
  return out + "]";
}

// LibTorch's archive reader accepts a stored tensor of any shape (it set_()s
// what it reads), so a checkpoint of another configuration would load and
// fail far away. Every tensor the model expects is checked by name and shape
// first, and every tensor the file holds must be one the model has.
void check_module_archive(torch::serialize::InputArchive& archive, const torch::nn::Module& module,
                          const std::string& prefix, const std::string& file) {
  std::set<std::string> expected;
  auto check = [&](const std::string& key, const torch::Tensor& want, bool is_buffer) {
    expected.insert(key);
    torch::Tensor stored;
    if (!archive.try_read(key, stored, is_buffer))
      throw Error(file + ": the checkpoint has no tensor '" + prefix + key + "' (another architecture or config)");
    if (stored.sizes() != want.sizes())
      throw Error(file + ": tensor '" + prefix + key + "' has shape " + shape_text(stored.sizes()) +
                  " in the checkpoint, the model built from the run's config expects " + shape_text(want.sizes()));
  };
  for (const auto& p : module.named_parameters(/*recurse=*/false)) check(p.key(), p.value(), false);
  for (const auto& b : module.named_buffers(/*recurse=*/false)) check(b.key(), b.value(), true);
  for (const auto& child : module.named_children()) {
    expected.insert(child.key());
    torch::serialize::InputArchive sub;
    if (!archive.try_read(child.key(), sub))
      throw Error(file + ": the checkpoint has no module '" + prefix + child.key() + "' (another architecture)");
    check_module_archive(sub, *child.value(), prefix + child.key() + ".", file);
  }
  for (const auto& key : archive.keys()) {
    if (!expected.count(key))
      throw Error(file + ": the checkpoint holds '" + prefix + key + "', which the model built from the run's config "
                  "does not have (another architecture or config)");
  }
}

}  // namespace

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
  archive.write("format_version", torch::tensor(kFormatVersion, torch::kInt64));
  // Read back before it replaces the previous checkpoint: a file that does not
  // load (a short write the stream did not report) never takes its place.
  auto verify = [&](const std::filesystem::path& written) {
    try {
      torch::serialize::InputArchive back;
      back.load_from(written.string());
      torch::Tensor stored;
      back.read("step", stored);
      if (stored.item<int64_t>() != step) throw Error(path.string() + ": checkpoint read back with another step");
    } catch (const c10::Error& e) {
      throw Error(path.string() + ": the checkpoint just written does not read back: " + e.what_without_backtrace());
    }
  };
  write_file_atomically(
      path, [&](std::ostream& out) { archive.save_to(out); }, verify);
}

int64_t load_checkpoint(const std::filesystem::path& path, torch::nn::Module& model,
                        torch::optim::Optimizer* optimizer, const torch::Device& device) {
  if (!std::filesystem::exists(path)) throw Error(path.string() + ": checkpoint not found");
  try {
    torch::serialize::InputArchive archive;
    archive.load_from(path.string(), device);
    torch::Tensor version;
    if (archive.try_read("format_version", version) && version.item<int64_t>() != kFormatVersion)
      throw Error(path.string() + ": checkpoint format version " + std::to_string(version.item<int64_t>()) +
                  ", this funphase reads version " + std::to_string(kFormatVersion));
    torch::serialize::InputArchive model_archive;
    archive.read("model", model_archive);
    check_module_archive(model_archive, model, "", path.string());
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
