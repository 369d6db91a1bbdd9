#include "funphase/train/checkpoint.h"

#include <algorithm>
#include <map>
#include <set>
#include <string>

#include <torch/serialize.h>
#include <torch/torch.h>

#include "funphase/core/atomic_file.h"
#include "funphase/core/error.h"
#include "funphase/runtime/safetensors.h"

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

// JSON text as a uint8 tensor (archives hold tensors) and back.
torch::Tensor text_tensor(const std::string& text) {
  auto t = torch::empty({static_cast<int64_t>(text.size())}, torch::kUInt8);
  std::copy(text.begin(), text.end(), t.data_ptr<uint8_t>());
  return t;
}

std::string tensor_text(const torch::Tensor& t) {
  auto c = t.to(torch::kCPU, torch::kUInt8).contiguous();
  return std::string(reinterpret_cast<const char*>(c.data_ptr<uint8_t>()), static_cast<size_t>(c.numel()));
}

// "key: A in the checkpoint, B in the run's config" for every key whose
// values differ (keys on one side only included).
std::string config_differences(const nlohmann::json& stored, const nlohmann::json& now) {
  std::string out;
  auto side = [](const nlohmann::json& j, const std::string& key) {
    return j.is_object() && j.contains(key) ? j.at(key).dump() : std::string("(absent)");
  };
  std::set<std::string> keys;
  for (const auto* j : {&stored, &now}) {
    if (j->is_object()) {
      for (const auto& item : j->items()) keys.insert(item.key());
    }
  }
  for (const auto& key : keys) {
    const std::string a = side(stored, key), b = side(now, key);
    if (a != b) out += (out.empty() ? "" : "; ") + key + ": " + a + " in the checkpoint, " + b + " now";
  }
  return out.empty() ? stored.dump() + " in the checkpoint, " + now.dump() + " now" : out;
}

// archive.save_to(stream) on a stream that fails (a full disk) throws from
// inside LibTorch's zip writer, whose destructor then writes the end of the
// file, fails again and throws out of a destructor: std::terminate, and the
// temporary file is left behind (measured with a file-size limit). So LibTorch
// is told every byte was taken; the stream keeps its failure, which
// write_file_atomically reports once the archive is done.
void save_archive(torch::serialize::OutputArchive& archive, std::ostream& out) {
  archive.save_to([&out](const void* data, size_t size) -> size_t {
    if (out) out.write(static_cast<const char*>(data), static_cast<std::streamsize>(size));
    return size;
  });
}

}  // namespace

void save_checkpoint(const std::filesystem::path& path, torch::nn::Module& model,
                     torch::optim::Optimizer* optimizer, int64_t step, const nlohmann::json& model_config) {
  // The weights inference reads go first: if this checkpoint then fails to
  // write (a full disk), they are newer than the checkpoint, never older, and
  // a resume from the older checkpoint rewrites both.
  save_weights(weights_path(path), model, step, model_config);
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
  if (!model_config.is_null()) archive.write("model_config", text_tensor(model_config.dump()));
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
      path, [&](std::ostream& out) { save_archive(archive, out); }, verify);
}

std::filesystem::path weights_path(const std::filesystem::path& checkpoint) {
  return std::filesystem::path(checkpoint).replace_extension(".safetensors");
}

namespace {
constexpr const char* kWeightsFormat = "funphase-weights";
constexpr const char* kWeightsVersion = "1";

NamedTensors model_tensors(const torch::nn::Module& model) {
  NamedTensors tensors;
  for (const auto& p : model.named_parameters()) tensors.emplace_back(p.key(), p.value());
  for (const auto& b : model.named_buffers()) tensors.emplace_back(b.key(), b.value());
  return tensors;
}
}  // namespace

void save_weights(const std::filesystem::path& path, const torch::nn::Module& model, int64_t step,
                  const nlohmann::json& model_config) {
  std::map<std::string, std::string> metadata = {
      {"format", kWeightsFormat}, {"format_version", kWeightsVersion}, {"step", std::to_string(step)}};
  if (!model_config.is_null()) metadata["model_config"] = model_config.dump();
  write_safetensors(path, model_tensors(model), metadata);
}

int64_t load_weights(const std::filesystem::path& path, torch::nn::Module& model,
                     const nlohmann::json& model_config) {
  const std::string file = path.string();
  SafetensorsFile stored = read_safetensors(path);
  auto meta = [&](const char* key) {
    auto it = stored.metadata.find(key);
    return it == stored.metadata.end() ? std::string() : it->second;
  };
  if (meta("format") != kWeightsFormat || meta("format_version") != kWeightsVersion)
    throw Error(file + ": not funphase weights of format version " + kWeightsVersion + " (format '" +
                meta("format") + "', version '" + meta("format_version") + "')");
  int64_t step = 0;
  {
    const std::string text = meta("step");
    size_t used = 0;
    try {
      step = std::stoll(text, &used);
    } catch (const std::exception&) {
      used = 0;
    }
    if (text.empty() || used != text.size()) throw Error(file + ": metadata step '" + text + "' is not a number");
  }
  if (!model_config.is_null() && !meta("model_config").empty()) {
    const auto config = nlohmann::json::parse(meta("model_config"), nullptr, /*allow_exceptions=*/false);
    if (config.is_discarded()) throw Error(file + ": metadata model_config is not valid JSON");
    if (config != model_config)
      throw Error(file + ": the weights were trained with another model config than the run's config.json now " +
                  "holds (edited after training?): " + config_differences(config, model_config));
  }
  // Every name, shape and dtype is checked before anything is copied, so a
  // refused file leaves the model as it was.
  std::map<std::string, torch::Tensor> by_name(stored.tensors.begin(), stored.tensors.end());
  NamedTensors targets = model_tensors(model);
  for (const auto& [name, target] : targets) {
    auto it = by_name.find(name);
    if (it == by_name.end()) throw Error(file + ": no tensor '" + name + "' (another architecture or config)");
    const torch::Tensor& value = it->second;
    if (value.sizes() != target.sizes() || value.scalar_type() != target.scalar_type())
      throw Error(file + ": tensor '" + name + "' is " + std::string(c10::toString(value.scalar_type())) + " " +
                  shape_text(value.sizes()) + ", the model expects " +
                  std::string(c10::toString(target.scalar_type())) + " " + shape_text(target.sizes()));
  }
  if (by_name.size() != targets.size()) {
    for (const auto& [name, value] : targets) by_name.erase(name);
    throw Error(file + ": holds '" + by_name.begin()->first + "', which the model built from the run's config " +
                "does not have (another architecture or config)");
  }
  torch::NoGradGuard no_grad;
  for (auto& [name, target] : targets) target.copy_(by_name.at(name));
  return step;
}

int64_t load_inference_weights(const std::filesystem::path& checkpoint, torch::nn::Module& model,
                               const torch::Device& device, const nlohmann::json& model_config) {
  const auto weights = weights_path(checkpoint);
  if (std::filesystem::exists(weights)) return load_weights(weights, model, model_config);
  return load_checkpoint(checkpoint, model, nullptr, device, model_config);
}

int64_t load_checkpoint(const std::filesystem::path& path, torch::nn::Module& model,
                        torch::optim::Optimizer* optimizer, const torch::Device& device,
                        const nlohmann::json& model_config) {
  if (!std::filesystem::exists(path)) throw Error(path.string() + ": checkpoint not found");
  try {
    torch::serialize::InputArchive archive;
    archive.load_from(path.string(), device);
    torch::Tensor version;
    if (archive.try_read("format_version", version) && version.item<int64_t>() != kFormatVersion)
      throw Error(path.string() + ": checkpoint format version " + std::to_string(version.item<int64_t>()) +
                  ", this funphase reads version " + std::to_string(kFormatVersion));
    torch::Tensor stored_config;
    if (!model_config.is_null() && archive.try_read("model_config", stored_config)) {
      const auto stored = nlohmann::json::parse(tensor_text(stored_config), nullptr, /*allow_exceptions=*/false);
      if (stored != model_config)
        throw Error(path.string() + ": the checkpoint was trained with another model config than the run's " +
                    "config.json now holds (edited after training?): " + config_differences(stored, model_config));
    }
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
