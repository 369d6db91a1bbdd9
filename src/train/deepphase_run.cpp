// DeepPhase run folders, evaluation and whole clips through a trained PAE.
// The training loop is in deepphase_trainer.cpp.
#include "funphase/train/deepphase_run.h"

#include <algorithm>
#include <cmath>

#include <nlohmann/json.hpp>
#include <torch/torch.h>

#include "funphase/core/atomic_file.h"
#include "funphase/core/error.h"
#include "funphase/core/json_reader.h"
#include "funphase/runtime/tensor_values.h"
#include "funphase/data/batch.h"
#include "funphase/data/canonical.h"
#include "funphase/motion/kinematics.h"
#include "funphase/motion/rotation.h"
#include "funphase/train/checkpoint.h"
#include "funphase/train/clip_codec.h"
#include "funphase/train/losses.h"
#include "funphase/train/run.h"
#include "prepared_clip.h"

namespace funphase::train {
namespace fs = std::filesystem;
using nlohmann::json;

namespace {

// The TrainOptions fields the PAE uses (deepphase_run.h), each written as
// the autoencoder's run config writes it.
json train_options_json(const TrainOptions& o) {
  static const char* const kUsed[] = {"steps",        "batch_size", "lr",          "min_lr",
                                      "warmup_steps", "weight_decay", "grad_clip", "val_every",
                                      "val_windows",  "checkpoint_every", "log_every", "seed",
                                      "speed_augment", "mirror_augment", "precision"};
  const json all = o;
  json used = json::object();
  for (const char* key : kUsed) used[key] = all.at(key);
  return used;
}

json rows_json(const torch::Tensor& t) {  // [T, K] -> [[...], ...]
  json rows = json::array();
  for (int64_t i = 0; i < t.size(0); ++i) rows.push_back(to_doubles(t[i]));
  return rows;
}

// ---- whole clips --------------------------------------------------------

using PreparedPaeClip = PreparedClip;

PreparedPaeClip prepare(const TrainedDeepPhase& trained, const data::Clip& clip) {
  const std::string name = clip.source.empty() ? clip.name : clip.source;
  bool known = false;
  for (const auto& s : trained.skeletons) known = known || s.same_topology(clip.skeleton);
  if (!known) {
    throw Error(name + ": skeleton (" + std::to_string(clip.skeleton.num_joints()) + " joints, root '" +
                (clip.skeleton.names.empty() ? std::string("?") : clip.skeleton.names[0]) +
                "') matches none of the run's training skeletons (" + trained.dir.string() + ")");
  }
  if (clip.num_joints() > trained.config.model.joints) {
    throw Error(name + ": " + std::to_string(clip.num_joints()) + " joints, the DeepPhase run has " +
                std::to_string(trained.config.model.joints));
  }
  return prepare_clip(clip, trained.fps(), trained.meta.stats);
}

struct Canonical {
  torch::Tensor features;  // [F, N] the PAE's input
  double yaw = 0, origin_x = 0, origin_z = 0;
};

// Frames `idx` [N] of the prepared clip in their canonical frame, as PAE
// features; joints past the clip's skeleton are padded with the identity as
// data::make_batch pads them.
Canonical canonical_window(const PreparedPaeClip& p, const torch::Tensor& idx, int64_t model_joints) {
  auto c = data::canonicalize(p.clip.rotations.index_select(0, idx), p.clip.root_positions.index_select(0, idx),
                              p.positions.index_select(0, idx), p.facing);
  auto rot6d = motion::matrix_to_6d(motion::quat_to_matrix(c.rotations));  // [N,J,6]
  const int64_t J = rot6d.size(1);
  if (J < model_joints) {
    auto pad = torch::tensor({1.0f, 0.0f, 0.0f, 0.0f, 1.0f, 0.0f}).expand({rot6d.size(0), model_joints - J, 6});
    rot6d = torch::cat({rot6d, pad}, 1);
  }
  auto root = (c.root_positions - p.root.mean) / p.root.std;
  Canonical w;
  w.features = nn::deepphase_features(rot6d.unsqueeze(0), root.unsqueeze(0))[0];
  w.yaw = c.yaw;
  w.origin_x = c.origin_x;
  w.origin_z = c.origin_z;
  return w;
}

// Runs windows' features [b, F, N] through the network on its device.
nn::DeepPhaseOutput run_windows(TrainedDeepPhase& trained, const std::vector<Canonical>& windows) {
  std::vector<torch::Tensor> x;
  for (const auto& w : windows) x.push_back(w.features);
  return trained.model->forward(torch::stack(x).to(trained.device));
}

}  // namespace

void save_deepphase_run_config(const fs::path& dir, const DeepPhaseRunConfig& c) {
  json model;
  nn::to_json(model, c.model);
  RunConfigFile file;
  file.kind = RunKind::DeepPhase;
  file.body = json{{"model", model},
                   {"train", train_options_json(c.train)},
                   {"data", data::run_data_json(c.sources, data::dataset_options_to_json(c.dataset))}};
  RunFolder(dir).write_config(file);
}

DeepPhaseRunConfig load_deepphase_run_config(const fs::path& dir) {
  const fs::path path = dir / run_files::kConfig;
  const json j = RunFolder(dir).read_config(RunKind::DeepPhase).body;
  DeepPhaseRunConfig c;
  read_naming_file(path.string(), "bad run config", [&] {
    nn::from_json(j.at("model"), c.model);
    from_json(j.at("train"), c.train);
    const auto& d = j.at("data");
    c.sources = data::run_data_sources(d, "data");
    c.dataset = data::dataset_options_from_json(d.at("options"));
  });
  c.model.validate(path.string(), false);
  return c;
}

void resolve_deepphase_config(nn::DeepPhaseConfig& model, const data::MotionDataset& dataset) {
  double fps = dataset.options().fps;
  if (!(fps > 0)) {
    for (const auto& clip : dataset.clips()) {
      if (fps > 0 && std::abs(clip.fps - fps) > 1e-6) {
        throw Error("DeepPhase needs one frame rate, the clips have " + std::to_string(fps) + " and " +
                    std::to_string(clip.fps) + " fps (" + clip.name + "): pass --fps");
      }
      fps = clip.fps;
    }
  }
  const int64_t joints = dataset.max_joints(), frames = dataset.options().window_frames;
  auto agree = [](const char* key, double have, double data) {
    if (have > 0 && std::abs(have - data) > 1e-9) {
      throw Error(std::string("DeepPhase model ") + key + " is " + std::to_string(have) + " but the data gives " +
                  std::to_string(data));
    }
  };
  agree("joints", static_cast<double>(model.joints), static_cast<double>(joints));
  agree("frames", static_cast<double>(model.frames), static_cast<double>(frames));
  agree("fps", model.fps, fps);
  model.joints = joints;
  model.frames = frames;
  model.fps = fps;
  model.validate(model.preset.empty() ? "DeepPhase config" : model.preset, true);
}

torch::Tensor deepphase_batch_features(const data::Batch& batch) {
  return nn::deepphase_features(batch.rot6d, batch.root_normalized);
}

torch::Tensor deepphase_loss(const torch::Tensor& reconstruction, const torch::Tensor& target,
                             const torch::Tensor& joint_mask) {
  TORCH_CHECK(reconstruction.sizes() == target.sizes() && reconstruction.dim() == 3, "deepphase_loss: shapes ",
              reconstruction.sizes(), " and ", target.sizes());
  auto per_joint = joint_mask.to(reconstruction.dtype()).repeat_interleave(6, 1);           // [B,6J]
  auto weight = torch::cat({per_joint, torch::ones({joint_mask.size(0), 3}, per_joint.options())}, 1);  // [B,F]
  TORCH_CHECK(weight.size(1) == reconstruction.size(1), "deepphase_loss: mask of ", joint_mask.size(1),
              " joints for ", reconstruction.size(1), " features");
  auto squared = (reconstruction - target).pow(2) * weight.unsqueeze(-1);
  return squared.sum() / (weight.sum() * static_cast<double>(reconstruction.size(2)));
}

ReconstructionMetrics evaluate_deepphase(nn::DeepPhase& model, const data::MotionDataset& dataset,
                                         const std::vector<data::WindowRef>& refs, torch::Device device,
                                         int64_t batch_size) {
  // Scored exactly as FunPhase is (FK of the prediction, the same sums); the
  // loss is the PAE's own.
  return score_windows(*model, dataset, refs, LossWeights{}, device, batch_size, [&](const data::Batch& batch) {
    auto x = deepphase_batch_features(batch);
    auto out = model->forward(x);
    auto [rot6d, root_norm] = nn::deepphase_split_features(out.reconstruction);
    return BatchDecode{{rot6d, root_norm}, deepphase_loss(out.reconstruction, x, batch.joint_mask)};
  });
}

std::string TrainedDeepPhase::label() const { return "DeepPhase-" + std::to_string(config.model.channels) + "C"; }

TrainedDeepPhase load_trained_deepphase(const fs::path& dir, torch::Device device) {
  TrainedDeepPhase t;
  t.dir = dir;
  t.config = load_deepphase_run_config(dir);
  if (!t.config.model.resolved()) {
    throw Error(dir.string() + ": DeepPhase model sizes (joints, frames, fps) missing from config.json");
  }
  t.meta = data::load_dataset_meta(dir);
  for (auto& s : load_skeletons(dir)) t.skeletons.push_back(std::move(s.skeleton));
  t.device = device;
  t.model = nn::DeepPhase(t.config.model);
  t.model->to(device);
  t.step = load_inference_weights(dir / run_files::kCheckpoint, *t.model, device, json(t.config.model));
  t.model->eval();
  return t;
}

data::Clip deepphase_reconstruct_clip(TrainedDeepPhase& trained, const data::Clip& clip) {
  torch::NoGradGuard no_grad;
  PreparedPaeClip p = prepare(trained, clip);
  const int64_t T = p.clip.num_frames(), N = trained.window_frames(), J = p.clip.num_joints();
  const int64_t Jm = trained.config.model.joints;
  const double fps = trained.fps();
  const double span = (N - 1) / fps, edge = 1.0 / fps;  // edges keep a small, non-zero weight

  auto rot_acc = torch::zeros({T, J, 6});
  auto root_acc = torch::zeros({T, 3});
  auto weight_acc = torch::zeros({T});
  const auto starts = overlapping_window_starts(T, N);
  const size_t chunk = 32;
  for (size_t first = 0; first < starts.size(); first += chunk) {
    std::vector<Canonical> windows;
    const size_t last = std::min(starts.size(), first + chunk);
    for (size_t i = first; i < last; ++i) {
      auto idx = (torch::arange(N, torch::kInt64) + starts[i]).clamp(0, T - 1);  // short clips repeat the end
      windows.push_back(canonical_window(p, idx, Jm));
    }
    auto out = run_windows(trained, windows);
    auto [rot6d_all, root_all] = nn::deepphase_split_features(out.reconstruction.cpu());
    for (size_t i = first; i < last; ++i) {
      const auto& w = windows[i - first];
      const int64_t b = static_cast<int64_t>(i - first);
      const int64_t n = std::min<int64_t>(N, T - starts[i]);  // real frames of this window
      auto rot6d = rot6d_all[b].slice(0, 0, n).slice(1, 0, J).clone();            // [n,J,6]
      auto root = root_all[b].slice(0, 0, n) * p.root.std + p.root.mean;           // [n,3] canonical cm
      auto turn = motion::rotation_about_y(torch::tensor(w.yaw, torch::kFloat32));
      root = torch::matmul(root, turn.transpose(0, 1)) +
             torch::tensor({w.origin_x, 0.0, w.origin_z}, torch::kFloat32);
      auto r0 = motion::sixd_to_matrix(rot6d.select(1, 0));
      rot6d.select(1, 0).copy_(motion::matrix_to_6d(torch::matmul(turn, r0)));
      auto u = torch::arange(n, torch::kFloat64) / fps;
      auto weight = (0.5 - 0.5 * torch::cos(2 * M_PI * (u + edge) / (span + 2 * edge))).to(torch::kFloat32);
      rot_acc.slice(0, starts[i], starts[i] + n).add_(rot6d * weight.view({-1, 1, 1}));
      root_acc.slice(0, starts[i], starts[i] + n).add_(root * weight.view({-1, 1}));
      weight_acc.slice(0, starts[i], starts[i] + n).add_(weight);
    }
  }
  auto norm = weight_acc.clamp_min(1e-12);
  data::Clip out;
  out.name = p.clip.name;
  out.source = p.clip.source;
  out.skeleton = p.clip.skeleton;
  out.fps = fps;
  out.labels = p.clip.labels;
  out.predefined_split = p.clip.predefined_split;
  out.rotations = motion::matrix_to_quat(motion::sixd_to_matrix(rot_acc / norm.view({-1, 1, 1})));
  out.root_positions = root_acc / norm.view({-1, 1});
  return out;
}

DeepPhaseFrames deepphase_encode_frames(TrainedDeepPhase& trained, const data::Clip& clip, int64_t batch_windows) {
  torch::NoGradGuard no_grad;
  if (batch_windows < 1) throw Error("batch_windows must be >= 1");
  PreparedPaeClip p = prepare(trained, clip);
  const int64_t T = p.clip.num_frames(), N = trained.window_frames(), Jm = trained.config.model.joints;
  std::vector<torch::Tensor> s, a, f, b;
  for (int64_t first = 0; first < T; first += batch_windows) {
    std::vector<Canonical> windows;
    for (int64_t t = first; t < std::min(T, first + batch_windows); ++t) {
      auto idx = (torch::arange(N, torch::kInt64) + (t - N / 2)).clamp(0, T - 1);
      windows.push_back(canonical_window(p, idx, Jm));
    }
    std::vector<torch::Tensor> x;
    for (const auto& w : windows) x.push_back(w.features);
    auto params = trained.model->phase(trained.model->encode(torch::stack(x).to(trained.device)));
    s.push_back(params.shift.cpu());
    a.push_back(params.amplitude.cpu());
    f.push_back(params.frequency.cpu());
    b.push_back(params.offset.cpu());
  }
  return {torch::cat(s), torch::cat(a), torch::cat(f), torch::cat(b)};
}

torch::Tensor deepphase_phase_manifold(TrainedDeepPhase& trained, const data::Clip& clip, int64_t batch_windows) {
  auto frames = deepphase_encode_frames(trained, clip, batch_windows);
  return nn::DeepPhaseImpl::manifold({frames.shift, frames.amplitude, frames.frequency, frames.offset});
}

json deepphase_frames_to_json(const TrainedDeepPhase& trained, const DeepPhaseFrames& frames) {
  auto manifold = nn::DeepPhaseImpl::manifold({frames.shift, frames.amplitude, frames.frequency, frames.offset});
  return json{{"format", "deepphase-phases"},
              {"version", 1},
              {"fps", trained.fps()},
              {"frames", frames.shift.size(0)},
              {"window_frames", trained.window_frames()},
              {"channels", trained.config.model.channels},
              {"shift", rows_json(frames.shift)},
              {"amplitude", rows_json(frames.amplitude)},
              {"frequency", rows_json(frames.frequency)},
              {"offset", rows_json(frames.offset)},
              {"manifold", rows_json(manifold)}};
}

}  // namespace funphase::train
