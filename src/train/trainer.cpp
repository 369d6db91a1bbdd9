#include "funphase/train/trainer.h"

#include <algorithm>
#include <cmath>
#include <random>
#include <sstream>

#include <nlohmann/json.hpp>
#include <torch/torch.h>

#include "funphase/core/atomic_file.h"
#include "funphase/runtime/precision.h"
#include "funphase/core/error.h"
#include "funphase/core/text.h"
#include "funphase/motion/rotation.h"
#include "funphase/train/checkpoint.h"
#include "funphase/train/query_targets.h"
#include "funphase/train/schedule.h"
#include "funphase/train/step_driver.h"
#include "funphase/train/training_loop.h"

namespace funphase::train {
namespace fs = std::filesystem;
using nlohmann::json;

namespace {

// Joint codes of every skeleton, padded to the dataset's largest joint count.
torch::Tensor padded_codes(const std::vector<SkeletonCodes>& skeletons, int64_t joints) {
  const int64_t dim = skeletons.front().codes.size(1);
  auto out = torch::zeros({static_cast<int64_t>(skeletons.size()), joints, dim});
  for (size_t s = 0; s < skeletons.size(); ++s) {
    const auto& c = skeletons[s].codes;
    out[static_cast<int64_t>(s)].slice(0, 0, c.size(0)).copy_(c);
  }
  return out;
}

// Whether this step's encoder sees the whole window (with probability
// `share`) instead of a random subset of its frames. Draws nothing when the
// share is 0 or 1, so runs with either keep their random streams.
bool whole_window_step(std::mt19937_64& rng, double share) {
  if (share <= 0.0) return false;
  if (share >= 1.0) return true;
  return std::uniform_real_distribution<double>(0.0, 1.0)(rng) < share;
}

// The time code's highest frequency may not pass half the Nyquist rate of
// the slowest training clip: above it, sin and cos of a frame's time flip
// from one frame to the next (at exactly Nyquist sin is 0 on every frame
// and cos alternates), a per-frame switch the decoder latches on to, and
// between frames it then has nothing to go by.
// (1 % of slack, so 29.97 fps data keeps the presets' 7.5 Hz.) Checked for new
// runs only: a run trained before the check existed resumes as it was.
void check_time_frequencies(const nn::FunPhaseConfig& model, const data::MotionDataset& dataset) {
  double slowest = 0;
  for (const auto& clip : dataset.clips()) slowest = slowest == 0 ? clip.fps : std::min(slowest, clip.fps);
  const double limit = 0.25 * slowest;
  if (slowest > 0 && model.time_max_freq > 1.01 * limit) {
    char text[256];
    std::snprintf(text, sizeof text,
                  "model %s: time_max_freq %.3g Hz is above half the Nyquist rate of the %.3g fps training data "
                  "(%.3g Hz); lower it in the config, or train at a higher --fps",
                  model.preset.c_str(), model.time_max_freq, slowest, limit);
    throw Error(text);
  }
}

// latent_at_query_time, latent_time_queries and latent_from_frames place a
// window's times on the latent axis as fractions of window_seconds: every
// training window must last that long.
void check_window_seconds(const nn::FunPhaseConfig& model, const data::MotionDataset& dataset) {
  if (!model.latent_at_query_time && !model.latent_time_queries && !model.latent_from_frames) return;
  const auto frames = static_cast<double>(dataset.options().window_frames);
  for (const auto& clip : dataset.clips()) {
    if (std::abs(frames / clip.fps - model.window_seconds) > 1e-6 * model.window_seconds) {
      char text[256];
      std::snprintf(text, sizeof text,
                    "model %s places times on its latent axis over %.4g s windows, but %.0f frames at %.4g fps "
                    "(clip %s) last %.4g s; train with --window %lld or change window_seconds",
                    model.preset.c_str(), model.window_seconds, frames, clip.fps, clip.name.c_str(), frames / clip.fps,
                    static_cast<long long>(std::llround(model.window_seconds * clip.fps)));
      throw Error(text);
    }
  }
}

// For each window, one of the same clip moved by up to half a window (later
// where the clip allows, else earlier; unmoved when it is shorter than that),
// and the move in window lengths (a window at speed v covers v source frames
// per output frame).
std::pair<std::vector<data::WindowRef>, torch::Tensor> moved_windows(const data::MotionDataset& dataset,
                                                                      const std::vector<data::WindowRef>& refs,
                                                                      std::mt19937_64& rng) {
  const int64_t frames = dataset.options().window_frames;
  std::uniform_int_distribution<int64_t> move(1, std::max<int64_t>(1, frames / 2));
  std::vector<data::WindowRef> moved;
  std::vector<double> shares;
  for (const auto& ref : refs) {
    const int64_t clip_frames = dataset.clips()[ref.clip].num_frames();
    const auto last = [&](int64_t start) { return static_cast<double>(start) + (frames - 1) * ref.speed; };
    int64_t m = move(rng);
    if (last(ref.start + m) > clip_frames - 1) m = ref.start - m >= 0 ? -m : 0;
    data::WindowRef later = ref;  // the same speed and mirror image
    later.start += m;
    moved.push_back(later);
    shares.push_back(static_cast<double>(m) / (ref.speed * static_cast<double>(frames)));
  }
  return {moved, torch::tensor(shares, torch::kFloat64)};
}

// One training step's loss: a batch of windows, the encoder's input (the
// whole window or a subset of its frames), the decoder's queries (times,
// continuous or on the grid, and joints) and the loss against the truth there.
StepResult autoencoder_step(nn::FunPhase& model, const TrainOptions& opt, const data::MotionDataset& dataset,
                            const std::vector<SkeletonCodes>& skeletons, BatchPrefetcher& batches,
                            torch::Device device, std::mt19937_64& rng) {
  auto batch = batches.take(rng);
  const auto& refs = batch.refs;
  const int64_t T = batch.times.size(1), J = batch.rot6d.size(2);
  const int64_t Q = std::clamp<int64_t>(std::llround(opt.query_time_fraction * T), std::min<int64_t>(2, T), T);
  const int64_t Jq = std::clamp<int64_t>(std::llround(opt.query_joint_fraction * J), 1, J);
  auto queries = opt.continuous_query_times ? continuous_queries(rng, T, Q) : grid_queries(sample_sorted(rng, T, Q));
  auto joints = sample_sorted(rng, J, Jq);
  auto targets = query_targets(batch, queries, dataset.skeletons());
  auto input = model_input(batch, skeletons);
  nn::DecodeQuery query{targets.times, input.joint_codes.index_select(1, joints.to(device))};
  if (opt.input_time_fraction_min < 1.0 && !whole_window_step(rng, opt.input_whole_window_share)) {
    auto seen = sample_input_frames(rng, T, opt.input_time_fraction_min).to(device);
    input.rot6d = input.rot6d.index_select(1, seen);
    input.root = input.root.index_select(1, seen);
    input.times = input.times.index_select(1, seen);
  }
  // Dropout draws from torch's generator: seeded from the step's sampler
  // (whose state the checkpoint keeps) for exact resume, after the windows
  // and queries, so that runs with and without dropout train on the same
  // ones. Without dropout nothing is drawn and runs sample as before.
  if (opt.dropout > 0) torch::manual_seed(rng());
  nn::EncodeResult encoded;
  nn::DecodeOutput out;
  {
    // bf16: the network's products under autocast, its outputs back in
    // float32 for the loss and forward kinematics.
    AutocastScope autocast(parse_precision(opt.precision), device.type());
    encoded = model->encode(input);
    out = model->decode(encoded.decoder_latent, query);
  }
  out.rot6d = out.rot6d.to(torch::kFloat32);
  out.root = out.root.to(torch::kFloat32);
  auto terms = funphase_loss(loss_inputs(batch, out, targets, joints, dataset), opt.weights);
  StepResult r{terms.total};
  r.terms = {{"rotation", terms.rotation}, {"root", terms.root}, {"fk", terms.fk},
             {"foot", terms.foot},         {"velocity", terms.velocity}};
  if (opt.weights.phase > 0 && encoded.params) {
    auto [moved, share] = moved_windows(dataset, refs, rng);
    auto second = model->encode(model_input(data::make_batch(dataset, moved, device), skeletons));
    auto phase = phase_consistency_loss(*encoded.params, *second.params, share.to(device));
    r.loss = r.loss + opt.weights.phase * phase;
    r.terms.push_back({"phase", phase});
  }
  return r;
}

}  // namespace

void check_joint_code(const nn::FunPhaseConfig& model, const std::vector<motion::Skeleton>& skeletons) {
  if (model.joint_code != "laplacian") return;
  for (const auto& s : skeletons) {
    if (!s.same_topology(skeletons.front())) {
      throw Error("model " + model.preset + ": the Laplacian joint code cannot be shared by skeletons of different "
                  "graphs ('" + skeletons.front().name + "', " + std::to_string(skeletons.front().num_joints()) +
                  " joints, and '" + s.name + "', " + std::to_string(s.num_joints()) +
                  "): train with --joint-code heat (heat diffusion, supp. 7.1)");
    }
  }
}

json metrics_json(const ReconstructionMetrics& m) {
  return json{{"loss", m.loss},
              {"position_error_cm", m.position_error_cm},
              {"rotation_error_rad", m.rotation_error_rad},
              {"root_error_cm", m.root_error_cm},
              {"windows", m.windows}};
}

DriverOptions driver_options(const TrainOptions& opt, const fs::path& dir, std::string label, std::string what) {
  return driver_options_for(opt, opt.val_every, std::move(label), std::move(what), dir / run_files::kCheckpoint,
                            dir / run_files::kLog);
}

nn::MotionInput model_input(const data::Batch& batch, const std::vector<SkeletonCodes>& skeletons) {
  const int64_t joints = batch.rot6d.size(2);
  int64_t widest = joints;
  for (const auto& s : skeletons) widest = std::max<int64_t>(widest, s.codes.size(0));
  auto codes = padded_codes(skeletons, widest).slice(1, 0, joints);
  auto device = batch.rot6d.device();
  nn::MotionInput input;
  input.rot6d = batch.rot6d;
  input.root = batch.root_normalized;
  input.times = batch.times;
  input.joint_codes = codes.index_select(0, batch.skeleton_index.cpu()).to(device);
  input.joint_mask = batch.joint_mask;
  return input;
}

LossInputs loss_inputs(const data::Batch& batch, const nn::DecodeOutput& out, const QueryTargets& targets,
                       const torch::Tensor& joints, const data::MotionDataset& dataset) {
  auto device = batch.rot6d.device();
  const int64_t jmax = batch.rot6d.size(2);
  LossInputs in;
  in.pred_rot6d = out.rot6d;
  in.pred_root = out.root;
  in.target_rot6d = targets.rot6d;
  in.target_root = targets.root_normalized;
  in.target_positions = targets.positions;
  in.query_joints = joints.to(device);
  in.query_times = targets.times;
  in.joint_mask = batch.joint_mask;
  in.offsets = batch.offsets;
  in.root_mean = batch.root_mean;
  in.root_std = batch.root_std;
  in.skeleton_index = batch.skeleton_index.to(device);
  if (const auto scales = skeleton_position_scales(dataset.skeletons()); !scales.empty())
    in.position_scale = torch::tensor(scales, torch::kFloat64).to(torch::kFloat32).index_select(0, batch.skeleton_index.cpu()).to(device);
  for (const auto& s : dataset.skeletons()) {
    std::vector<int64_t> parents = s.parents;
    parents.resize(static_cast<size_t>(std::max<int64_t>(jmax, s.num_joints())), 0);
    parents.resize(static_cast<size_t>(jmax));
    in.parents.push_back(parents);
    in.feet.push_back(motion::find_foot_joints(s));
  }
  return in;
}

LossInputs loss_inputs(const data::Batch& batch, const nn::DecodeOutput& out, const torch::Tensor& frames,
                       const torch::Tensor& joints, const data::MotionDataset& dataset) {
  return loss_inputs(batch, out, query_targets(batch, grid_queries(frames), dataset.skeletons()), joints, dataset);
}

void JointErrorSums::add(const data::Batch& batch, const torch::Tensor& pred_positions,
                         const torch::Tensor& pred_rot6d) {
  auto mask = batch.joint_mask.unsqueeze(1).to(torch::kFloat32);  // [B,1,J]
  position_cm += ((pred_positions - batch.positions).norm(2, -1) * mask).sum().item<double>();
  auto angle = motion::geodesic_angle(motion::sixd_to_matrix(pred_rot6d), motion::sixd_to_matrix(batch.rot6d));
  rotation_rad += (angle * mask).sum().item<double>();
  joint_frames += (mask.sum() * batch.times.size(1)).item<double>();
}

ReconstructionMetrics score_windows(torch::nn::Module& module, const data::MotionDataset& dataset,
                                    const std::vector<data::WindowRef>& refs, const LossWeights& weights,
                                    torch::Device device, int64_t batch_size,
                                    const std::function<BatchDecode(const data::Batch&)>& decode) {
  ReconstructionMetrics m;
  if (refs.empty()) return m;
  torch::NoGradGuard no_grad;
  const bool was_training = module.is_training();
  module.eval();
  double loss = 0, root = 0;
  JointErrorSums errors;
  for (size_t first = 0; first < refs.size(); first += static_cast<size_t>(batch_size)) {
    std::vector<data::WindowRef> chunk(refs.begin() + static_cast<std::ptrdiff_t>(first),
                                       refs.begin() + static_cast<std::ptrdiff_t>(std::min(refs.size(), first + batch_size)));
    auto batch = data::make_batch(dataset, chunk, device);
    const BatchDecode out = decode(batch);
    const int64_t T = batch.times.size(1), J = batch.rot6d.size(2);
    auto li = loss_inputs(batch, out.decoded, torch::arange(T, torch::kInt64), torch::arange(J, torch::kInt64), dataset);
    auto terms = funphase_loss(li, weights);
    const auto b = static_cast<double>(chunk.size());
    loss += (out.loss.defined() ? out.loss : terms.total).item<double>() * b;
    errors.add(batch, terms.pred_positions, out.decoded.rot6d);
    auto root_cm = out.decoded.root * li.root_std + li.root_mean;
    root += (root_cm - batch.root).norm(2, -1).mean().item<double>() * b;
    m.windows += static_cast<int64_t>(chunk.size());
  }
  m.loss = loss / m.windows;
  m.position_error_cm = errors.mean_position_cm();
  m.rotation_error_rad = errors.mean_rotation_rad();
  m.root_error_cm = root / m.windows;
  if (was_training) module.train();
  return m;
}

ReconstructionMetrics evaluate_reconstruction(nn::FunPhase& model, const data::MotionDataset& dataset,
                                              const std::vector<SkeletonCodes>& skeletons,
                                              const std::vector<data::WindowRef>& refs, const LossWeights& weights,
                                              torch::Device device, int64_t batch_size) {
  return score_windows(*model, dataset, refs, weights, device, batch_size, [&](const data::Batch& batch) {
    auto input = model_input(batch, skeletons);
    return BatchDecode{model->forward(input, {batch.times, input.joint_codes}), {}};
  });
}

TrainResult train_autoencoder(const RunConfig& config, const data::MotionDataset& dataset, const fs::path& dir,
                              torch::Device device, bool resume, const Reporting& reporting) {
  const TrainOptions& opt = config.train;
  validate(opt);
  const auto& train_refs = training_windows(dataset);
  if (!resume) check_time_frequencies(config.model, dataset);
  if (!resume) check_joint_code(config.model, dataset.skeletons());
  if (resume) data::check_same_dataset(dir, dataset.meta(), data::describe_sources(config.sources));
  check_window_seconds(config.model, dataset);
  const std::string mirroring = check_mirroring(opt, dataset);
  fs::create_directories(dir);
  torch::manual_seed(static_cast<uint64_t>(opt.seed));
  nn::FunPhase model(config.model);
  model->to(device);
  const int64_t dropout_blocks = model->set_dropout(opt.dropout);
  auto skeletons = compute_skeleton_codes(config.model, dataset.skeletons());
  const TrainingWindows windows(dataset, train_refs, data::source_weights(config.sources));
  torch::optim::AdamW optimizer(model->parameters(),
                                torch::optim::AdamWOptions(opt.lr).weight_decay(opt.weight_decay));
  DriverOptions driver = driver_options(opt, dir, "train", "training");
  driver.reporting = reporting;
  driver.model_config = config.model;
  if (!resume && !config.init_run.empty()) {
    // Fine-tuning: the parent's weights, a fresh optimizer and schedule.
    load_inference_weights(fs::path(config.init_run) / run_files::kCheckpoint, *model, device, json(config.model));
  }
  const int64_t first_step = open_run_state(driver, *model, optimizer, device, resume);
  const bool writer = writes_run_files(driver);
  if (writer) save_run_config(dir, config);  // a resumed run records an extended step count
  if (!resume && writer) {
    data::save_dataset_meta(dir, dataset.meta());
    save_skeletons(dir, skeletons);
  }
  if (writer) reporting.say(format_text("%s (%s), %lld parameters, %zu train / %zu val windows, %s",
               config.model.preset.c_str(), config.model.use_phase ? "FunPhase" : "Function AE",
               static_cast<long long>(model->parameter_count()), train_refs.size(),
               dataset.windows(data::Split::Val).size(), first_step > 0 ? ("resuming at step " + std::to_string(first_step)).c_str() : "from scratch"));
  if (writer && !mirroring.empty()) reporting.say(mirroring);
  if (writer && opt.dropout > 0)
    reporting.say(format_text("residual dropout %g in %lld transformer blocks", opt.dropout,
                              static_cast<long long>(dropout_blocks)));

  const CosineSchedule schedule{opt.lr, opt.min_lr, opt.warmup_steps, opt.steps};
  DriverHooks hooks;
  hooks.learning_rate = [&](int64_t step) { return schedule.at(step); };
  BatchPrefetcher batches = training_batches(dataset, windows, opt, device);
  hooks.ahead = batches.ahead_hook();
  hooks.step = [&](int64_t, std::mt19937_64& rng) {
    return autoencoder_step(model, opt, dataset, skeletons, batches, device, rng);
  };
  TrainResult result = run_autoencoder_steps(
      driver, hooks, *model, optimizer, first_step, opt, dataset, dir, [&](const std::vector<data::WindowRef>& refs) {
        return evaluate_reconstruction(model, dataset, skeletons, refs, opt.weights, device);
      });
  result.prefetched_batches = batches.prefetched();
  return result;
}

namespace {

// With several sources, each one's held-out quality on its own (as many
// windows as the pooled test, 4·val_windows, spread over its test split):
// {name: metrics}; empty with one source.
json test_by_source(const data::MotionDataset& dataset, int64_t val_windows, const WindowEvaluator& evaluate) {
  std::vector<std::string> names;
  const auto refs = data::windows_by_source(dataset, dataset.windows(data::Split::Test), &names);
  json out = json::object();
  if (refs.size() < 2) return out;
  for (size_t g = 0; g < refs.size(); ++g)
    if (!refs[g].empty()) out[names[g]] = metrics_json(evaluate(spread(refs[g], 4 * val_windows)));
  return out;
}

}  // namespace

TrainResult run_autoencoder_steps(const DriverOptions& driver, DriverHooks hooks, torch::nn::Module& model,
                                  torch::optim::Optimizer& optimizer, int64_t first_step, const TrainOptions& opt,
                                  const data::MotionDataset& dataset, const fs::path& dir,
                                  const WindowEvaluator& evaluate, json extra) {
  const auto val_refs = spread(dataset.windows(data::Split::Val), opt.val_windows);
  TrainResult result;
  if (!val_refs.empty()) {
    hooks.validate = [&](int64_t) {
      result.val = evaluate(val_refs);
      return json{{"val_loss", result.val.loss},
                  {"val_position_cm", result.val.position_error_cm},
                  {"val_rotation_rad", result.val.rotation_error_rad}};
    };
  }
  const DriverResult run = run_steps(driver, hooks, model, optimizer, first_step);
  result.first_step = run.first_step;
  result.steps_done = run.steps_done;
  result.windows_per_second = run.items_per_second();
  if (!writes_run_files(driver)) return result;  // the primary scores and writes the run
  if (val_refs.empty() || result.steps_done == 0) result.val = evaluate(val_refs);
  // Held-out quality of the final model, beside the run (more windows than
  // the periodic validation, spread over the whole test split).
  const auto test = evaluate(spread(dataset.windows(data::Split::Test), 4 * opt.val_windows));
  extra["step"] = opt.steps;
  extra["val"] = metrics_json(result.val);
  extra["test"] = metrics_json(test);
  extra["train_windows_per_second"] = result.windows_per_second;
  const auto by_source = test_by_source(dataset, opt.val_windows, evaluate);
  if (!by_source.empty()) extra["test_by_source"] = by_source;
  RunFolder(dir).write_metrics(extra);
  return result;
}

}  // namespace funphase::train
