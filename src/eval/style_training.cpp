#include "funphase/eval/style_training.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <map>
#include <set>
#include <sstream>

#include <nlohmann/json.hpp>
#include <torch/torch.h>

#include "funphase/core/atomic_file.h"
#include "funphase/core/error.h"
#include "funphase/runtime/torch_compat.h"
#include "funphase/data/canonical.h"
#include "funphase/data/dataset.h"
#include "funphase/data/resample.h"
#include "funphase/motion/kinematics.h"
#include "funphase/motion/rotation.h"
#include "funphase/train/checkpoint.h"
#include "funphase/train/step_driver.h"

namespace funphase::eval {
namespace fs = std::filesystem;

namespace {

constexpr const char* kConfigFile = "classifier.json";
constexpr const char* kWeightsFile = "classifier.pt";
constexpr const char* kLogFile = "log.jsonl";

// Style frames [T, J, 3] of a clip already at the classifier's rate.
torch::Tensor frames_of(const data::Clip& clip) {
  torch::Tensor positions =
      motion::forward_kinematics(motion::quat_to_matrix(clip.rotations), clip.root_positions, clip.skeleton).positions;
  return style_frames(positions, clip.rotations.select(1, 0), data::find_facing_joints(clip.skeleton));
}

// Class predictions [N] of windows, eval mode, in batches.
torch::Tensor batched(StyleClassifier& model, const torch::Tensor& windows, bool want_features, torch::Device device) {
  torch::NoGradGuard no_grad;
  const bool was_training = model->is_training();
  model->eval();
  std::vector<torch::Tensor> parts;
  const int64_t n = windows.size(0), chunk = 512;
  for (int64_t i = 0; i < n; i += chunk) {
    torch::Tensor x = windows.slice(0, i, std::min(n, i + chunk)).to(device);
    parts.push_back((want_features ? model->features(x) : model->forward(x)).to(torch::kCPU));
  }
  if (was_training) model->train();
  if (parts.empty()) {
    const int64_t width = want_features ? model->config().feature_dim : model->config().classes;
    return torch::empty({0, width});
  }
  return torch::cat(parts, 0);
}

struct Accuracy {
  double window = 0.0, clip = 0.0;
};

// Window-level and clip-level (mean logits over a clip's windows) accuracy.
Accuracy accuracy_of(StyleClassifier& model, const torch::Tensor& windows, const torch::Tensor& labels,
                     const torch::Tensor& clip_ids, torch::Device device) {
  Accuracy acc;
  if (windows.size(0) == 0) return acc;
  torch::Tensor logits = batched(model, windows, false, device);
  acc.window = logits.argmax(1).eq(labels).to(torch::kFloat64).mean().item<double>();
  std::map<int64_t, std::vector<int64_t>> rows;  // clip -> its windows
  auto id = clip_ids.accessor<int64_t, 1>();
  for (int64_t i = 0; i < clip_ids.size(0); ++i) rows[id[i]].push_back(i);
  int64_t right = 0;
  for (const auto& [clip, r] : rows) {
    torch::Tensor index = torch::tensor(r, torch::kInt64);
    int64_t pred = logits.index_select(0, index).mean(0).argmax().item<int64_t>();
    right += pred == labels[r.front()].item<int64_t>();
  }
  acc.clip = static_cast<double>(right) / static_cast<double>(rows.size());
  return acc;
}

std::string fps_number(double fps) {  // "%g": 30, 29.97
  char buf[32];
  std::snprintf(buf, sizeof buf, "%g", fps);
  return buf;
}

nlohmann::json config_json(const StyleClassifierConfig& c) {
  return {{"joints", c.joints},         {"window_frames", c.window_frames}, {"classes", c.classes},
          {"conv1_channels", c.conv1_channels}, {"conv2_channels", c.conv2_channels}, {"hidden", c.hidden},
          {"feature_dim", c.feature_dim}, {"dropout", c.dropout},         {"leaky_slope", c.leaky_slope}};
}

nlohmann::json options_json(const StyleTrainOptions& o) {
  return {{"label_kind", o.label_kind}, {"fps", o.fps},           {"window_frames", o.window_frames},
          {"stride", o.stride},         {"heldout_fraction", o.heldout_fraction},
          {"split_seed", o.split_seed}, {"seed", o.seed},         {"epochs", o.epochs},
          {"batch_size", o.batch_size}, {"lr", o.lr},             {"data_path", o.data_path}};
}

}  // namespace

void validate_style_train_options(const StyleTrainOptions& o) {
  auto bad = [](const std::string& what) { throw Error("style classifier training: " + what); };
  if (o.label_kind.empty()) bad("label kind must not be empty");
  if (!(o.fps > 0 && std::isfinite(o.fps))) bad("fps must be positive, got " + fps_number(o.fps));
  if (o.window_frames < 3) bad("window must be at least 3 frames, got " + std::to_string(o.window_frames));
  if (o.stride < 1) bad("stride must be at least 1, got " + std::to_string(o.stride));
  if (!(o.heldout_fraction > 0 && o.heldout_fraction < 1))
    bad("held-out fraction must be in (0, 1), got " + std::to_string(o.heldout_fraction));
  if (o.epochs < 1) bad("epochs must be at least 1, got " + std::to_string(o.epochs));
  if (o.batch_size < 2) bad("batch size must be at least 2 (batch norm), got " + std::to_string(o.batch_size));
  if (!(o.lr > 0 && std::isfinite(o.lr))) bad("learning rate must be positive");
}

std::vector<int> style_clip_roles(const std::vector<data::Clip>& clips, const StyleTrainOptions& o) {
  std::vector<int> roles(clips.size(), -1);
  std::vector<data::Clip> labelled;  // split_clips reads names and predefined splits only
  std::vector<size_t> where;
  for (size_t c = 0; c < clips.size(); ++c) {
    auto it = clips[c].labels.find(o.label_kind);
    if (it == clips[c].labels.end() || it->second.empty()) continue;
    data::Clip light;
    light.name = clips[c].name;
    light.predefined_split = clips[c].predefined_split;
    light.labels = clips[c].labels;
    labelled.push_back(std::move(light));
    where.push_back(c);
  }
  if (labelled.empty()) return roles;
  data::DatasetOptions split_opts;
  split_opts.val_fraction = 0.0;
  split_opts.test_fraction = o.heldout_fraction;
  split_opts.seed = o.split_seed;
  const auto splits = data::split_clips(labelled, split_opts);
  for (size_t i = 0; i < where.size(); ++i) roles[where[i]] = splits[i] == data::Split::Train ? 0 : 1;
  return roles;
}

int64_t TrainedStyleClassifier::class_index(const std::string& label) const {
  auto it = std::find(classes.begin(), classes.end(), label);
  return it == classes.end() ? -1 : static_cast<int64_t>(it - classes.begin());
}

namespace {

// The classifier's classes (sorted label values) and skeleton, from the
// clips carrying a `o.label_kind` label (funphase::Error when none does,
// when only one value occurs, or when their skeletons differ).
TrainedStyleClassifier classifier_frame(const std::vector<data::Clip>& all_clips, const StyleTrainOptions& o,
                                        const fs::path& out) {
  std::vector<const data::Clip*> clips;
  std::set<std::string> class_set;
  for (const auto& clip : all_clips) {
    auto it = clip.labels.find(o.label_kind);
    if (it == clip.labels.end() || it->second.empty()) continue;
    if (!clips.empty() && !clip.skeleton.same_topology(clips.front()->skeleton)) {
      throw Error("style classifier training: clip '" + clip.name + "' has another skeleton topology than '" +
                  clips.front()->name + "'; one classifier reads one skeleton");
    }
    clips.push_back(&clip);
    class_set.insert(it->second);
  }
  if (clips.empty()) throw Error("style classifier training: no clip carries a '" + o.label_kind + "' label");
  if (class_set.size() < 2) {
    throw Error("style classifier training: only one '" + o.label_kind + "' value (" + *class_set.begin() +
                "); at least 2 classes are needed");
  }
  TrainedStyleClassifier result;
  result.options = o;
  result.dir = out;
  result.classes.assign(class_set.begin(), class_set.end());
  result.joint_names = clips.front()->skeleton.names;
  result.parents = clips.front()->skeleton.parents;

  return result;
}

// Windows of canonical joint positions, with labels and clip ids, of the
// training clips and of the held-out ones (split by clip, seeded: the
// dataset module's split, so the same seed gives the same clips).
struct StyleWindowSets {
  torch::Tensor train_x, train_y, train_ids;  // [N, W, J, 3] float32, [N] int64, [N] int64
  torch::Tensor held_x, held_y, held_ids;
};

StyleWindowSets style_window_sets(const std::vector<data::Clip>& all_clips, const StyleTrainOptions& o,
                                  TrainedStyleClassifier& result) {
  const auto roles = style_clip_roles(all_clips, o);
  std::vector<torch::Tensor> win[2], lab[2], ids[2];
  int64_t clip_count[2] = {0, 0};
  for (size_t c = 0; c < all_clips.size(); ++c) {
    if (roles[c] < 0) continue;
    const int part = roles[c];
    data::Clip clip = all_clips[c].fps == o.fps ? all_clips[c] : data::resample(all_clips[c], o.fps);
    torch::Tensor w = style_windows(frames_of(clip), o.window_frames, o.stride);
    if (w.size(0) == 0) continue;
    const int64_t cls = result.class_index(clip.labels.at(o.label_kind));
    win[part].push_back(w);
    lab[part].push_back(torch::full({w.size(0)}, cls, torch::kInt64));
    ids[part].push_back(torch::full({w.size(0)}, static_cast<int64_t>(c), torch::kInt64));
    ++clip_count[part];
  }
  if (win[0].empty()) {
    throw Error("style classifier training: no training window (every training clip is shorter than " +
                std::to_string(o.window_frames) + " frames at " + fps_number(o.fps) + " fps)");
  }
  auto cat_or_empty = [&](std::vector<torch::Tensor>& v, std::vector<int64_t> empty_shape, torch::Dtype dtype) {
    return v.empty() ? torch::empty(empty_shape, dtype) : torch::cat(v, 0);
  };
  const int64_t J = static_cast<int64_t>(result.joint_names.size());
  StyleWindowSets w{torch::cat(win[0], 0), torch::cat(lab[0], 0), torch::cat(ids[0], 0),
                    cat_or_empty(win[1], {0, o.window_frames, J, 3}, torch::kFloat32),
                    cat_or_empty(lab[1], {0}, torch::kInt64), cat_or_empty(ids[1], {0}, torch::kInt64)};
  result.train_windows = w.train_x.size(0);
  result.heldout_windows = w.held_x.size(0);
  result.train_clips = clip_count[0];
  result.heldout_clips = clip_count[1];
  return w;
}

// Trains `model` on the windows for o.epochs epochs of full batches through
// the step driver: one log line per epoch with the held-out accuracy.
// Returns the last epoch's mean training loss.
double fit_classifier(StyleClassifier& model, torch::optim::Optimizer& optimizer, const StyleWindowSets& sets,
                      const StyleTrainOptions& o, const fs::path& out) {
  const auto start_time = std::chrono::steady_clock::now();
  const torch::Tensor &train_x = sets.train_x, &train_y = sets.train_y;
  const int64_t n = train_x.size(0);
  const int64_t batch = std::min(o.batch_size, n);
  const int64_t steps_per_epoch = std::max<int64_t>(1, n / batch);
  train::DriverOptions driver;
  driver.label = "train-classifier";
  driver.what = "style classifier training";
  driver.steps = o.epochs * steps_per_epoch;
  driver.items_per_step = batch;
  driver.log_every = 0;                 // one line per epoch, from the epoch-end hook
  driver.val_every = steps_per_epoch;   // the epoch-end hook
  driver.seed = o.seed;
  driver.log = out / kLogFile;
  driver.reporting = o.reporting;
  train::open_run_state(driver, *model, optimizer, torch::kCPU, false);

  auto generator = at::detail::createCPUGenerator(o.seed);
  torch::Tensor order;
  double loss_sum = 0.0, final_loss = 0.0;
  int64_t right = 0, seen = 0;
  train::DriverHooks hooks;
  hooks.learning_rate = [&](int64_t) { return o.lr; };
  hooks.step = [&](int64_t step, std::mt19937_64&) {
    const int64_t s = step % steps_per_epoch;
    if (s == 0) order = torch::randperm(n, generator, torch::kInt64);
    // Full batches only (a batch of 1 has no batch-norm statistics);
    // the leftover windows are in another permutation next epoch.
    torch::Tensor idx = order.slice(0, s * batch, (s + 1) * batch);
    torch::Tensor x = train_x.index_select(0, idx), y = train_y.index_select(0, idx);
    torch::Tensor logits = model->forward(x);
    torch::Tensor loss = torch::nn::functional::cross_entropy(logits, y);
    loss_sum += loss.item<double>() * static_cast<double>(idx.size(0));
    right += logits.argmax(1).eq(y).sum().item<int64_t>();
    seen += idx.size(0);
    return train::StepResult{loss};
  };
  hooks.validate = [&](int64_t done) {  // the end of an epoch
    final_loss = loss_sum / static_cast<double>(seen);
    Accuracy held = accuracy_of(model, sets.held_x, sets.held_y, sets.held_ids, torch::kCPU);
    nlohmann::json line{{"epoch", done / steps_per_epoch},
                        {"loss", final_loss},
                        {"train_accuracy", static_cast<double>(right) / static_cast<double>(seen)},
                        {"heldout_accuracy", held.window},
                        {"heldout_clip_accuracy", held.clip},
                        {"seconds", std::chrono::duration<double>(std::chrono::steady_clock::now() - start_time).count()}};
    loss_sum = 0.0;
    right = seen = 0;
    return line;
  };
  train::run_steps(driver, hooks, *model, optimizer, 0);
  return final_loss;
}

}  // namespace

StyleTrainResult train_style_classifier(const std::vector<data::Clip>& all_clips, const StyleTrainOptions& o,
                                        const fs::path& out) {
  validate_style_train_options(o);
  const auto start_time = std::chrono::steady_clock::now();
  TrainedStyleClassifier result = classifier_frame(all_clips, o, out);
  const StyleWindowSets sets = style_window_sets(all_clips, o, result);
  result.config.joints = static_cast<int64_t>(result.joint_names.size());
  result.config.window_frames = o.window_frames;
  result.config.classes = static_cast<int64_t>(result.classes.size());
  torch::manual_seed(o.seed);
  StyleClassifier model(result.config);
  model->set_input_statistics(sets.train_x);
  torch::optim::Adam optimizer(model->parameters(), torch::optim::AdamOptions(o.lr));

  fs::create_directories(out);
  const double final_loss = fit_classifier(model, optimizer, sets, o, out);
  model->eval();
  Accuracy train_acc = accuracy_of(model, sets.train_x, sets.train_y, sets.train_ids, torch::kCPU);
  Accuracy held = accuracy_of(model, sets.held_x, sets.held_y, sets.held_ids, torch::kCPU);
  result.heldout_accuracy = held.window;
  result.heldout_clip_accuracy = held.clip;
  result.epochs_done = o.epochs;
  result.model = model;

  // Weights and input statistics only: a finished classifier is not resumed,
  // and Adam's two moments would triple the file (36 -> 100 MB on Bandai Namco).
  train::save_checkpoint(out / kWeightsFile, *model, nullptr, o.epochs);
  nlohmann::json doc{{"format", "funphase style classifier 1"},
                     {"config", config_json(result.config)},
                     {"options", options_json(o)},
                     {"classes", result.classes},
                     {"joint_names", result.joint_names},
                     {"parents", result.parents},
                     {"epochs_done", result.epochs_done},
                     {"train_windows", result.train_windows},
                     {"train_clips", result.train_clips},
                     {"heldout_windows", result.heldout_windows},
                     {"heldout_clips", result.heldout_clips},
                     {"train_accuracy", train_acc.window},
                     {"heldout_accuracy", result.heldout_accuracy},
                     {"heldout_clip_accuracy", result.heldout_clip_accuracy},
                     {"torch_version", compat::torch_version()}};
  write_text_atomically(out / kConfigFile, doc.dump(2) + "\n");

  StyleTrainResult r;
  r.classifier = std::move(result);
  r.final_loss = final_loss;
  r.train_accuracy = train_acc.window;
  r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start_time).count();
  return r;
}

TrainedStyleClassifier load_style_classifier(const fs::path& dir, torch::Device device) {
  const fs::path config_path = dir / kConfigFile;
  if (!fs::exists(config_path)) {
    throw Error(dir.string() + ": not a style classifier folder (no " + kConfigFile +
                "; train one with funphase train-classifier)");
  }
  TrainedStyleClassifier t;
  t.dir = dir;
  t.device = device;
  try {
    auto doc = nlohmann::json::parse(read_file(config_path));
    const auto& c = doc.at("config");
    t.config.joints = c.at("joints");
    t.config.window_frames = c.at("window_frames");
    t.config.classes = c.at("classes");
    t.config.conv1_channels = c.at("conv1_channels");
    t.config.conv2_channels = c.at("conv2_channels");
    t.config.hidden = c.at("hidden");
    t.config.feature_dim = c.at("feature_dim");
    t.config.dropout = c.at("dropout");
    t.config.leaky_slope = c.at("leaky_slope");
    const auto& op = doc.at("options");
    t.options.label_kind = op.at("label_kind");
    t.options.fps = op.at("fps");
    t.options.window_frames = op.at("window_frames");
    t.options.stride = op.at("stride");
    t.options.heldout_fraction = op.at("heldout_fraction");
    t.options.split_seed = op.at("split_seed");
    t.options.seed = op.at("seed");
    t.options.epochs = op.at("epochs");
    t.options.batch_size = op.at("batch_size");
    t.options.lr = op.at("lr");
    t.options.data_path = op.at("data_path");
    t.classes = doc.at("classes").get<std::vector<std::string>>();
    t.joint_names = doc.at("joint_names").get<std::vector<std::string>>();
    t.parents = doc.at("parents").get<std::vector<int64_t>>();
    t.epochs_done = doc.at("epochs_done");
    t.train_windows = doc.at("train_windows");
    t.train_clips = doc.at("train_clips");
    t.heldout_windows = doc.at("heldout_windows");
    t.heldout_clips = doc.at("heldout_clips");
    t.heldout_accuracy = doc.at("heldout_accuracy");
    t.heldout_clip_accuracy = doc.at("heldout_clip_accuracy");
  } catch (const nlohmann::json::exception& e) {
    throw InputError(config_path.string(), 0, std::string("malformed classifier description: ") + e.what());
  }
  if (static_cast<int64_t>(t.classes.size()) != t.config.classes ||
      static_cast<int64_t>(t.joint_names.size()) != t.config.joints || t.parents.size() != t.joint_names.size()) {
    throw InputError(config_path.string(), 0, "classes or joints disagree with the config");
  }
  validate_style_classifier_config(t.config);
  t.model = StyleClassifier(t.config);
  train::load_inference_weights(dir / kWeightsFile, *t.model, device);
  t.model->to(device);
  t.model->eval();
  return t;
}

torch::Tensor clip_style_windows(const TrainedStyleClassifier& t, const data::Clip& clip, int64_t stride) {
  if (clip.skeleton.names != t.joint_names || clip.skeleton.parents != t.parents) {
    throw Error(clip.name + ": its skeleton (" + std::to_string(clip.num_joints()) +
                " joints) is not the one the style classifier " + t.dir.string() + " reads (" +
                std::to_string(t.joint_names.size()) + " joints, same names and parents)");
  }
  data::Clip at_rate = clip.fps == t.options.fps ? clip : data::resample(clip, t.options.fps);
  return style_windows(frames_of(at_rate), t.config.window_frames, stride > 0 ? stride : t.options.stride);
}

torch::Tensor style_features(const TrainedStyleClassifier& t, const torch::Tensor& windows) {
  StyleClassifier model = t.model;
  return batched(model, windows, true, t.device);
}

torch::Tensor style_logits(const TrainedStyleClassifier& t, const torch::Tensor& windows) {
  StyleClassifier model = t.model;
  return batched(model, windows, false, t.device);
}

}  // namespace funphase::eval
