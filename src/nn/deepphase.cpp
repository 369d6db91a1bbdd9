#include "funphase/nn/deepphase.h"

#include <cmath>
#include <filesystem>
#include <set>

#include <nlohmann/json.hpp>
#include <torch/torch.h>

#include "funphase/core/atomic_file.h"
#include "funphase/core/error.h"
#include "funphase/core/json_reader.h"
#include "funphase/core/preset_path.h"
#include "funphase/nn/attention.h"

namespace funphase::nn {
namespace {

namespace fs = std::filesystem;

template <typename T>
void read_key(const nlohmann::json& json, const char* key, T& out, bool required) {
  auto it = json.find(key);
  if (it == json.end()) {
    if (required) throw Error(std::string(key) + ": missing key");
    return;
  }
  try {
    out = it->get<T>();
  } catch (const nlohmann::json::exception&) {
    throw Error(std::string(key) + ": wrong type (" + it->type_name() + ")");
  }
}

}  // namespace

void DeepPhaseConfig::validate(const std::string& source, bool need_resolved) const {
  require_value(channels >= 1, source, "channels", "must be >= 1");
  require_value(hidden >= 0, source, "hidden", "must be >= 0 (0 = the joint count)");
  require_value(joints >= 0, source, "joints", "must be >= 0");
  require_value(frames >= 0, source, "frames", "must be >= 0");
  require_value(padding == "zeros" || padding == "circular", source, "padding", "must be \"zeros\" or \"circular\"");
  require_value(fps >= 0 && std::isfinite(fps), source, "fps", "must be >= 0");
  if (need_resolved) {
    require_value(joints >= 1, source, "joints", "must be >= 1 (set from the training data)");
    require_value(frames >= 4, source, "frames", "must be >= 4 for a meaningful spectrum");
    require_value(fps > 0, source, "fps", "must be > 0 (set from the training data)");
  }
}

void to_json(nlohmann::json& json, const DeepPhaseConfig& c) {
  json = nlohmann::json{{"preset", c.preset}, {"channels", c.channels}, {"hidden", c.hidden},
                        {"joints", c.joints}, {"frames", c.frames},     {"fps", c.fps}};
  // Zero padding is written as no key: checkpoints compare the config they
  // were trained with as JSON, and those written before the key had none.
  if (c.padding != "zeros") json["padding"] = c.padding;
}

void from_json(const nlohmann::json& json, DeepPhaseConfig& c) {
  static const std::set<std::string> known = {"preset", "channels", "hidden", "joints", "frames", "fps", "padding"};
  if (!json.is_object()) throw Error("DeepPhase config must be a JSON object");
  for (const auto& item : json.items()) {
    if (!known.count(item.key())) throw Error(item.key() + ": unknown key");
  }
  DeepPhaseConfig out;
  read_key(json, "preset", out.preset, false);
  read_key(json, "channels", out.channels, true);
  read_key(json, "hidden", out.hidden, false);
  read_key(json, "joints", out.joints, false);
  read_key(json, "frames", out.frames, false);
  read_key(json, "fps", out.fps, false);
  read_key(json, "padding", out.padding, false);  // runs written before it padded with zeros
  c = out;
}

DeepPhaseConfig load_deepphase_preset(const std::string& name_or_path) {
  // "deepphase_<name>" first, then <name> itself: a FunPhase preset named by
  // mistake is found and reported as the wrong kind below.
  const fs::path path = find_preset_file(name_or_path, {"DeepPhase", "deepphase_", true});
  nlohmann::json json;
  try {
    json = nlohmann::json::parse(read_file(path));
  } catch (const nlohmann::json::parse_error& e) {
    throw InputError(path.string(), 0, std::string("invalid JSON: ") + e.what());
  }
  DeepPhaseConfig config;
  try {
    config = json.get<DeepPhaseConfig>();
  } catch (const InputError&) {
    throw;
  } catch (const Error& e) {
    throw InputError(path.string(), 0, std::string(e.what()) + " (is this a DeepPhase preset?)");
  }
  if (config.preset.empty()) config.preset = path.stem().string();
  config.validate(path.string(), false);
  return config;
}

torch::Tensor deepphase_features(const torch::Tensor& rot6d, const torch::Tensor& root) {
  TORCH_CHECK(rot6d.dim() == 4 && rot6d.size(3) == 6, "deepphase_features: rot6d [B,T,J,6] expected, got ",
              rot6d.sizes());
  TORCH_CHECK(root.dim() == 3 && root.size(2) == 3 && root.size(0) == rot6d.size(0) && root.size(1) == rot6d.size(1),
              "deepphase_features: root [B,T,3] matching rot6d expected, got ", root.sizes());
  auto per_frame = torch::cat({rot6d.flatten(2), root.to(rot6d.dtype())}, -1);  // [B,T,6J+3]
  return per_frame.transpose(1, 2).contiguous();
}

std::pair<torch::Tensor, torch::Tensor> deepphase_split_features(const torch::Tensor& features) {
  TORCH_CHECK(features.dim() == 3 && features.size(1) >= 9 && (features.size(1) - 3) % 6 == 0,
              "deepphase_split_features: [B, 6J+3, T] expected, got ", features.sizes());
  const int64_t joints = (features.size(1) - 3) / 6;
  auto per_frame = features.transpose(1, 2);  // [B,T,F]
  auto rot6d = per_frame.slice(-1, 0, 6 * joints).reshape({features.size(0), features.size(2), joints, 6});
  auto root = per_frame.slice(-1, 6 * joints);
  return {rot6d, root};
}

DeepPhaseImpl::DeepPhaseImpl(DeepPhaseConfig config) : config_(std::move(config)) {
  config_.validate(config_.preset.empty() ? "DeepPhase config" : config_.preset, true);
  const int64_t F = config_.input_features(), H = config_.hidden_channels(), M = config_.channels;
  const int64_t N = config_.frames;
  auto conv_options = [N](int64_t in, int64_t out) { return torch::nn::Conv1dOptions(in, out, N).bias(true); };
  enc1 = register_module("enc1", torch::nn::Conv1d(conv_options(F, H)));
  enc_norm = register_module("enc_norm", torch::nn::LayerNorm(torch::nn::LayerNormOptions({N})));
  enc2 = register_module("enc2", torch::nn::Conv1d(conv_options(H, M)));
  phase_ = register_module("phase", PhaseLayer(M, N));
  dec1 = register_module("dec1", torch::nn::Conv1d(conv_options(M, H)));
  dec_norm = register_module("dec_norm", torch::nn::LayerNorm(torch::nn::LayerNormOptions({N})));
  dec2 = register_module("dec2", torch::nn::Conv1d(conv_options(H, F)));
}

torch::Tensor DeepPhaseImpl::conv(torch::nn::Conv1d& layer, const torch::Tensor& x) const {
  // Kernel N over N frames: N//2 frames before, N−1−N//2 after keeps the
  // length N (for odd N this is DeepPhase's symmetric padding N//2), filled
  // with zeros or with the window's other end.
  const int64_t N = config_.frames;
  if (config_.padding == "circular") {
    namespace F = torch::nn::functional;
    return layer->forward(F::pad(x, F::PadFuncOptions({N / 2, N - 1 - N / 2}).mode(torch::kCircular)));
  }
  return layer->forward(torch::constant_pad_nd(x, {N / 2, N - 1 - N / 2}, 0));
}

torch::Tensor DeepPhaseImpl::encode(const torch::Tensor& x) {
  TORCH_CHECK(x.dim() == 3 && x.size(1) == config_.input_features() && x.size(2) == config_.frames,
              "DeepPhase: input [B,", config_.input_features(), ",", config_.frames, "] expected, got ", x.sizes());
  auto y = torch::elu(layer_norm(enc_norm, conv(enc1, x)));
  return conv(enc2, y);
}

PhaseParams DeepPhaseImpl::phase(const torch::Tensor& latent) {
  PhaseParams p = phase_->forward(latent);
  // PhaseLayer counts bin k as k/(2π) cycles per unit of its 2π-long axis;
  // here bin k is k / window_seconds Hz.
  p.frequency = p.frequency * (2.0 * M_PI / config_.window_seconds());
  return p;
}

torch::Tensor DeepPhaseImpl::time_grid(int64_t frames, double fps, const torch::TensorOptions& options) {
  return (torch::arange(frames, options.requires_grad(false)) - 0.5 * static_cast<double>(frames - 1)) / fps;
}

torch::Tensor DeepPhaseImpl::rebuild(const PhaseParams& p) const {
  TORCH_CHECK(p.frequency.defined() && p.shift.defined() && p.amplitude.defined() && p.offset.defined(),
              "DeepPhase::rebuild: all four parameters are needed");
  auto t = time_grid(config_.frames, config_.fps, p.frequency.options());
  return p.amplitude.unsqueeze(-1) * torch::sin(2.0 * M_PI * (p.frequency.unsqueeze(-1) * t - p.shift.unsqueeze(-1))) +
         p.offset.unsqueeze(-1);
}

torch::Tensor DeepPhaseImpl::decode(const torch::Tensor& signal) {
  TORCH_CHECK(signal.dim() == 3 && signal.size(1) == config_.channels && signal.size(2) == config_.frames,
              "DeepPhase: signal [B,", config_.channels, ",", config_.frames, "] expected, got ", signal.sizes());
  auto y = torch::elu(layer_norm(dec_norm, conv(dec1, signal)));
  return conv(dec2, y);
}

DeepPhaseOutput DeepPhaseImpl::forward(const torch::Tensor& x) {
  DeepPhaseOutput out;
  out.latent = encode(x);
  out.params = phase(out.latent);
  out.signal = rebuild(out.params);
  out.reconstruction = decode(out.signal);
  return out;
}

int64_t DeepPhaseImpl::parameter_count() const {
  int64_t n = 0;
  for (const auto& p : parameters()) n += p.numel();
  return n;
}

}  // namespace funphase::nn
