// The linear floor of Table 1: a PCA autoencoder of the runs' own windows.
#include "funphase/eval/pca_method.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <utility>

#include <nlohmann/json.hpp>
#include <torch/torch.h>

#include "funphase/core/error.h"
#include "funphase/data/canonical.h"
#include "funphase/data/resample.h"
#include "funphase/motion/kinematics.h"
#include "funphase/motion/rotation.h"
#include "funphase/train/clip_codec.h"

namespace funphase::eval {

// One fit: the windows of one run's training split, a PCA per skeleton
// topology, with as many directions as the largest PCA that shares it.
struct PcaFit {
  data::DatasetOptions options;    // the run's, as it cut its windows
  data::NormalizationStats stats;  // of the training windows (root mean and deviation)
  std::filesystem::path like_dir;
  std::string like_label;
  std::map<std::string, data::Split> splits;  // clip name -> its split in that run
  int64_t train_clips = 0;
  struct Topology {
    std::vector<std::string> names;
    std::vector<int64_t> parents;
    Pca pca;
    int64_t train_windows = 0;  // windows of the training split on this topology
    int64_t fit_windows = 0;    // of them, those the directions were fitted on
  };
  std::vector<Topology> topologies;
};

namespace {

int64_t used_components(const Pca& pca, int64_t k) {
  const int64_t all = pca.components();
  return k < 0 || k > all ? all : k;
}

std::shared_ptr<const PcaFit> fit_like(const Method& like, const std::vector<data::Clip>& clips,
                                       int64_t max_components, const PcaOptions& options) {
  torch::NoGradGuard no_grad;
  if (options.max_fit_windows < 0)
    throw Error("PCA: max_fit_windows must be >= 0, got " + std::to_string(options.max_fit_windows));
  auto fit = std::make_shared<PcaFit>();
  fit->options = like.dataset_options();
  fit->like_dir = like.run_dir();
  fit->like_label = like.label();
  const std::string what = "PCA fitted like " + (like.run_dir().empty() ? like.label() : like.run_dir().string());
  const auto splits = like.split_of(clips);
  if (splits.size() != clips.size())
    throw Error(what + ": " + std::to_string(splits.size()) + " splits for " + std::to_string(clips.size()) + " clips");
  std::vector<data::Clip> train;
  for (size_t i = 0; i < clips.size(); ++i) {
    fit->splits[clips[i].name] = splits[i];
    if (splits[i] != data::Split::Train) continue;
    train.push_back(clips[i]);
    train.back().predefined_split.clear();
  }
  if (train.empty()) throw Error(what + ": no clip is in its training split");
  // The clips are cut in time already (eval::runs_cut), and every one of
  // them is training data here: the run's rate, window and stride, no split.
  data::DatasetOptions cut = fit->options;
  cut.split_in_time = false;
  cut.val_fraction = 0;
  cut.test_fraction = 0;
  const data::MotionDataset dataset(std::move(train), cut);
  fit->stats = dataset.stats();
  fit->train_clips = static_cast<int64_t>(dataset.clips().size());

  std::vector<std::vector<data::WindowRef>> by_topology(fit->stats.topologies.size());
  for (const auto& ref : dataset.windows(data::Split::Train)) {
    const int64_t t = fit->stats.topology_of(dataset.clips()[static_cast<size_t>(ref.clip)].skeleton);
    by_topology[static_cast<size_t>(t)].push_back(ref);
  }
  for (size_t t = 0; t < by_topology.size(); ++t) {
    const auto& all = by_topology[t];
    if (all.empty()) continue;  // every clip on this skeleton is shorter than a window
    const auto n = static_cast<int64_t>(all.size());
    const int64_t used = options.max_fit_windows > 0 ? std::min(n, options.max_fit_windows) : n;
    torch::Tensor rows;
    for (int64_t i = 0; i < used; ++i) {
      const data::Window w = dataset.window(all[static_cast<size_t>(i * n / used)]);  // spread evenly
      const auto x = pca_window_features(w.rot6d, w.root, fit->stats);
      if (!rows.defined()) rows = torch::empty({used, x.size(0)}, torch::kFloat64);
      rows[i].copy_(x);
    }
    PcaFit::Topology topology;
    topology.names = fit->stats.topologies[t].names;
    topology.parents = fit->stats.topologies[t].parents;
    topology.pca = fit_pca(rows, max_components);
    topology.train_windows = n;
    topology.fit_windows = used;
    fit->topologies.push_back(std::move(topology));
  }
  if (fit->topologies.empty())
    throw Error(what + ": its training clips have no window of " + std::to_string(cut.window_frames) + " frames");
  return fit;
}

// Whether two methods cut the same training windows of `clips`.
bool same_windows(const Method& a, const Method& b, const std::vector<data::Clip>& clips) {
  if (&a == &b) return true;
  const auto& x = a.dataset_options();
  const auto& y = b.dataset_options();
  return x.fps == y.fps && x.window_frames == y.window_frames && x.stride == y.stride &&
         a.split_of(clips) == b.split_of(clips);
}

}  // namespace

torch::Tensor Pca::encode(const torch::Tensor& x, int64_t k) const {
  return torch::matmul(x.to(torch::kFloat64) - mean, basis.slice(0, 0, used_components(*this, k)).t());
}

torch::Tensor Pca::decode(const torch::Tensor& code) const {
  const int64_t k = code.size(-1);
  if (k > components()) {
    throw Error("PCA: a code of " + std::to_string(k) + " numbers, but only " + std::to_string(components()) +
                " components");
  }
  return mean + torch::matmul(code.to(torch::kFloat64), basis.slice(0, 0, k));
}

torch::Tensor Pca::reconstruct(const torch::Tensor& x, int64_t k) const { return decode(encode(x, k)); }

double Pca::explained_variance(int64_t k) const {
  if (!(total_variance > 0)) return std::nan("");
  return variance.slice(0, 0, used_components(*this, k)).sum().item<double>() / total_variance;
}

Pca fit_pca(const torch::Tensor& rows, int64_t max_components) {
  torch::NoGradGuard no_grad;
  if (!rows.defined() || rows.dim() != 2 || rows.size(0) < 1 || rows.size(1) < 1)
    throw Error("PCA: expected rows [N >= 1, D >= 1]");
  if (max_components < 0) throw Error("PCA: the number of components must be >= 0, got " + std::to_string(max_components));
  const auto x = rows.detach().cpu().to(torch::kFloat64).contiguous();
  const int64_t n = x.size(0), d = x.size(1);
  Pca pca;
  pca.samples = n;
  pca.mean = x.mean(0);
  const auto centred = x - pca.mean;
  pca.total_variance = centred.square().sum().item<double>() / static_cast<double>(n);
  // The smaller of the two matrices with the same non-zero eigenvalues.
  const bool gram = n <= d;
  const auto scatter = gram ? torch::matmul(centred, centred.t()) : torch::matmul(centred.t(), centred);
  const auto eig = torch::linalg_eigh(scatter, "L");  // ascending
  const auto values = std::get<0>(eig).flip({0});
  const auto vectors = std::get<1>(eig).flip({1});
  const double top = values.size(0) > 0 ? values[0].item<double>() : 0.0;
  int64_t m = top > 0 ? (values > 1e-12 * top).sum().item<int64_t>() : 0;  // a prefix: values descend
  m = std::min(m, max_components);
  if (m == 0) {
    pca.basis = torch::zeros({0, d}, torch::kFloat64);
  } else if (gram) {
    // v_i = Xc^T u_i / sqrt(λ_i), then orthonormalised: QR keeps the span of
    // every leading subset, so the first k rows stay the top-k subspace.
    const auto v = torch::matmul(vectors.slice(1, 0, m).t(), centred) / values.slice(0, 0, m).sqrt().unsqueeze(1);
    pca.basis = std::get<0>(torch::linalg_qr(v.t())).t().contiguous();
  } else {
    pca.basis = vectors.slice(1, 0, m).t().contiguous();
  }
  pca.variance = values.slice(0, 0, m) / static_cast<double>(n);
  return pca;
}

torch::Tensor pca_window_features(const torch::Tensor& rot6d, const torch::Tensor& root_cm,
                                  const data::NormalizationStats& stats) {
  const auto mean = torch::tensor(stats.root_mean, torch::kFloat64);
  const auto scale = torch::tensor(stats.root_std, torch::kFloat64);
  const auto root = (root_cm.to(torch::kFloat64) - mean) / scale;
  return torch::cat({rot6d.to(torch::kFloat64).reshape({-1}), root.reshape({-1})});
}

PcaMethod::PcaMethod(std::shared_ptr<const PcaFit> fit, int64_t components)
    : fit_(std::move(fit)), components_(components) {
  if (!fit_) throw Error("PCA: no fit");
  if (components_ < 1) throw Error("PCA: the number of components must be >= 1, got " + std::to_string(components_));
}

std::string PcaMethod::label() const { return name() + "-" + std::to_string(components_); }

const std::filesystem::path& PcaMethod::run_dir() const {
  static const std::filesystem::path none;
  return none;
}

std::vector<data::Split> PcaMethod::split_of(const std::vector<data::Clip>& clips) const {
  auto out = data::split_clips(clips, fit_->options);
  for (size_t i = 0; i < clips.size(); ++i) {
    auto it = fit_->splits.find(clips[i].name);
    if (it != fit_->splits.end()) out[i] = it->second;
  }
  return out;
}

const data::DatasetOptions& PcaMethod::dataset_options() const { return fit_->options; }

const data::NormalizationStats& PcaMethod::stats() const { return fit_->stats; }

const Pca& PcaMethod::pca_of(const motion::Skeleton& skeleton, const std::string& source) const {
  for (const auto& t : fit_->topologies) {
    if (t.names == skeleton.names && t.parents == skeleton.parents) return t.pca;
  }
  throw Error("clip '" + source + "': " + label() + " was fitted on no window of its skeleton (" +
              std::to_string(skeleton.num_joints()) + " joints)");
}

torch::Tensor PcaMethod::reconstruct_features(const torch::Tensor& features, const motion::Skeleton& skeleton) const {
  torch::NoGradGuard no_grad;
  return pca_of(skeleton, "features").reconstruct(features, components_);
}

data::Clip PcaMethod::reconstruct(const data::Clip& clip) {
  torch::NoGradGuard no_grad;
  const Pca& pca = pca_of(clip.skeleton, clip.name);
  const auto& o = fit_->options;
  const double fps = o.fps > 0 ? o.fps : clip.fps;
  data::Clip c = std::abs(clip.fps - fps) > 1e-9 ? data::resample(clip, fps) : clip;
  data::validate_clip(c);
  const int64_t T = c.num_frames(), W = o.window_frames, J = c.num_joints();
  if (T < W) {  // one window, padded with the last frame
    const auto idx = torch::arange(W, torch::kInt64).clamp_max(T - 1);
    c.rotations = c.rotations.index_select(0, idx);
    c.root_positions = c.root_positions.index_select(0, idx);
  }
  // Windows cut and canonicalised as data::MotionDataset::window cuts the training ones.
  const auto positions =
      motion::forward_kinematics(motion::quat_to_matrix(c.rotations), c.root_positions, c.skeleton).positions;
  const auto facing = data::find_facing_joints(c.skeleton);
  const auto root_mean = torch::tensor(fit_->stats.root_mean, torch::kFloat64);
  const auto root_std = torch::tensor(fit_->stats.root_std, torch::kFloat64);
  const int64_t rotation_numbers = W * J * 6;
  train::WindowBlend blend(T, J, (W - 1) / fps, 1.0 / fps);
  for (int64_t start : train::overlapping_window_starts(T, W)) {
    const auto w = data::canonicalize(c.rotations.narrow(0, start, W), c.root_positions.narrow(0, start, W),
                                      positions.narrow(0, start, W), facing);
    const auto x = pca_window_features(motion::matrix_to_6d(motion::quat_to_matrix(w.rotations)), w.root_positions,
                                       fit_->stats);
    const auto y = pca.reconstruct(x, components_);  // [D]
    const int64_t n = std::min(W, T - start);        // real frames of this window
    auto rot6d = y.slice(0, 0, rotation_numbers).view({W, J, 6}).slice(0, 0, n).to(torch::kFloat32);
    auto root = (y.slice(0, rotation_numbers).view({W, 3}).slice(0, 0, n) * root_std + root_mean).to(torch::kFloat32);
    blend.add(torch::arange(start, start + n, torch::kInt64), torch::arange(n, torch::kFloat64) / fps, rot6d, root,
              w.yaw, w.origin_x, w.origin_z, /*root_joint=*/true);
  }
  data::Clip out = c;
  out.rotations = motion::matrix_to_quat(motion::sixd_to_matrix(blend.rot6d()));
  out.root_positions = blend.root();
  if (std::abs(out.fps - clip.fps) > 1e-9) out = data::resample(out, clip.fps);
  out.name = clip.name;
  out.labels = clip.labels;
  return out;
}

nlohmann::json PcaMethod::describe() const {
  using nlohmann::json;
  json topologies = json::array();
  for (const auto& t : fit_->topologies) {
    const double explained = t.pca.explained_variance(components_);
    topologies.push_back({{"joints", static_cast<int64_t>(t.names.size())},
                          {"feature_numbers", t.pca.mean.size(0)},
                          {"train_windows", t.train_windows},
                          {"fit_windows", t.fit_windows},
                          {"components", used_components(t.pca, components_)},
                          {"explained_variance", std::isfinite(explained) ? json(explained) : json(nullptr)}});
  }
  return {{"method", name()},
          {"label", label()},
          {"components", components_},
          {"code_numbers", code_numbers()},
          {"fitted_like", fit_->like_dir.string()},
          {"fitted_like_label", fit_->like_label},
          {"fps", fit_->options.fps},
          {"window_frames", fit_->options.window_frames},
          {"stride", fit_->options.stride},
          {"train_clips", fit_->train_clips},
          {"topologies", topologies}};
}

std::vector<std::unique_ptr<PcaMethod>> make_pca_methods(const Method& like, const std::vector<data::Clip>& clips,
                                                         const std::vector<int64_t>& components,
                                                         const PcaOptions& options) {
  std::vector<std::unique_ptr<PcaMethod>> out;
  if (components.empty()) return out;
  for (int64_t k : components) {
    if (k < 1) throw Error("PCA: the number of components must be >= 1, got " + std::to_string(k));
  }
  const auto fit = fit_like(like, clips, *std::max_element(components.begin(), components.end()), options);
  for (int64_t k : components) out.push_back(std::make_unique<PcaMethod>(fit, k));
  return out;
}

std::unique_ptr<PcaMethod> make_pca_method(const Method& like, const std::vector<data::Clip>& clips,
                                           int64_t components, const PcaOptions& options) {
  auto made = make_pca_methods(like, clips, {components}, options);
  return std::move(made.front());
}

std::vector<std::unique_ptr<PcaMethod>> make_pca_floor(const std::vector<Method*>& methods,
                                                       const std::vector<data::Clip>& clips,
                                                       const std::vector<int64_t>& sizes, const PcaOptions& options) {
  std::vector<std::unique_ptr<PcaMethod>> out;
  if (methods.empty()) return out;
  // Distinct sizes in order, each with the method it is fitted like.
  std::vector<std::pair<int64_t, const Method*>> wanted;
  auto known = [&wanted](int64_t k) {
    return std::any_of(wanted.begin(), wanted.end(), [k](const auto& w) { return w.first == k; });
  };
  if (!sizes.empty()) {
    for (int64_t k : sizes) {
      if (!known(k)) wanted.emplace_back(k, methods.front());
    }
  } else {
    for (const Method* m : methods) {
      const int64_t k = m->code_numbers();
      if (k > 0 && !known(k)) wanted.emplace_back(k, m);
    }
  }
  // One fit per distinct set of training windows.
  std::vector<const Method*> likes;
  std::vector<std::vector<int64_t>> groups;
  for (const auto& w : wanted) {
    size_t g = 0;
    while (g < likes.size() && !same_windows(*likes[g], *w.second, clips)) ++g;
    if (g == likes.size()) {
      likes.push_back(w.second);
      groups.emplace_back();
    }
    groups[g].push_back(w.first);
  }
  std::map<int64_t, std::unique_ptr<PcaMethod>> by_size;
  for (size_t g = 0; g < likes.size(); ++g) {
    for (auto& made : make_pca_methods(*likes[g], clips, groups[g], options)) {
      const int64_t k = made->components();
      by_size[k] = std::move(made);
    }
  }
  for (const auto& w : wanted) out.push_back(std::move(by_size.at(w.first)));
  return out;
}

}  // namespace funphase::eval
