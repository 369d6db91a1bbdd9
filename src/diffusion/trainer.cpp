#include "funphase/diffusion/trainer.h"

#include <algorithm>
#include <cmath>
#include <random>
#include <set>

#include <nlohmann/json.hpp>
#include <torch/torch.h>

#include "funphase/core/atomic_file.h"
#include "funphase/core/error.h"
#include "funphase/core/json_reader.h"
#include "funphase/core/text.h"
#include "funphase/data/batch.h"
#include "funphase/diffusion/context_sampling.h"
#include "funphase/diffusion/schedule.h"
#include "funphase/train/same_statistics.h"
#include "funphase/train/schedule.h"
#include "funphase/train/step_driver.h"
#include "funphase/train/trainer.h"
#include "funphase/train/training_loop.h"
#include "state.h"

namespace funphase::diffusion {
namespace fs = std::filesystem;
using nlohmann::json;

void save_diffusion_run_config(const fs::path& dir, const DiffusionRunConfig& c) {
  train::RunConfigFile file;
  file.kind = train::RunKind::Diffusion;
  file.parent = {c.ae_run, c.ae_fingerprint};
  file.body = json{{"diffusion", c.diffusion}, {"data_sources", data::sources_to_json(c.sources)}, {"classes", c.classes}};
  train::RunFolder(dir).write_config(file);
}

DiffusionRunConfig load_diffusion_run_config(const fs::path& dir) {
  const fs::path path = dir / train::run_files::kConfig;
  const train::RunConfigFile file = train::RunFolder(dir).read_config(train::RunKind::Diffusion);
  const json& j = file.body;
  DiffusionRunConfig c;
  read_naming_file(path.string(), "malformed diffusion run config", [&] {
    JsonObjectReader r(j, "config");
    r.required("diffusion", c.diffusion);
    r.required("classes", c.classes);
    c.ae_run = file.parent.run;
    c.ae_fingerprint = file.parent.fingerprint;
    if (c.ae_run.empty()) throw Error("no autoencoder run (the config's parent)");
    if (j.contains("data_sources")) {
      json sources;
      r.required("data_sources", sources);
      c.sources = data::sources_from_json(sources, "data_sources");
    } else {  // written before several sources: one, named as load_sources would
      data::DataSource one;
      one.format = "auto";
      r.optional("data_path", one.path);
      r.optional("data_format", one.format);
      r.optional("label_pattern", one.label_pattern);
      one.name = data::default_source_name(one.path);
      if (!one.path.empty()) c.sources.push_back(one);
    }
    r.finish();
  });
  return c;
}

namespace {

// The autoencoder's joint codes in the dataset's skeleton order.
std::vector<train::SkeletonCodes> dataset_codes(const train::TrainedModel& ae, const data::MotionDataset& dataset) {
  std::vector<train::SkeletonCodes> out;
  for (const auto& s : dataset.skeletons()) {
    out.push_back(ae.skeletons[static_cast<size_t>(train::match_skeleton(ae, s, "dataset skeleton"))]);
  }
  return out;
}

std::vector<data::WindowRef> slice(const std::vector<data::WindowRef>& refs, size_t first, size_t count) {
  return {refs.begin() + static_cast<std::ptrdiff_t>(first),
          refs.begin() + static_cast<std::ptrdiff_t>(std::min(refs.size(), first + count))};
}

// Standardised context tokens [B, C, D] (CPU): the autoencoder's encoding of
// `input` for the rows with context, zeros for the others.
torch::Tensor context_tokens(train::TrainedModel& ae, const nn::MotionInput& input,
                             const std::vector<bool>& with_context, const LatentStats& stats, double f_max,
                             bool transform, int64_t C, int64_t D) {
  const auto B = static_cast<int64_t>(with_context.size());
  std::vector<int64_t> rows;
  for (int64_t b = 0; b < B; ++b) {
    if (with_context[static_cast<size_t>(b)]) rows.push_back(b);
  }
  auto context = torch::zeros({B, C, D});
  if (rows.empty()) return context;
  torch::NoGradGuard no_grad;
  auto sel = torch::tensor(rows, torch::kInt64).to(ae.device);
  nn::MotionInput part{input.rot6d.index_select(0, sel), input.root.index_select(0, sel),
                       input.times.index_select(0, sel), input.joint_codes.index_select(0, sel),
                       input.joint_mask.index_select(0, sel)};
  auto enc = ae.model->encode(part);
  context.index_copy_(0, sel.cpu(), stats.standardize(encoding_tokens(enc, f_max, transform).cpu().to(torch::kFloat32)));
  return context;
}

// The loss of one denoising step and everything it reads: a batch of
// training windows' standardised latents z0, noised at random timesteps,
// each with its class (or the null class) and, for a share of them, a
// partial-motion context encoded by the autoencoder.
struct DiffusionStep {
  train::TrainedModel& ae;
  const data::MotionDataset& dataset;
  const DiffusionTrainOptions& opt;
  detail::DiffusionState state;  // shared with the caller (a module holder)
  const torch::Tensor& z_all;  // [n, C, D] standardised latents of the train windows (CPU)
  const LatentStats& stats;
  const NoiseSchedule& schedule;
  std::vector<train::SkeletonCodes> codes;  // the autoencoder's, in the dataset's skeleton order
  double f_max = 0;
  bool transform = false;
  int64_t C = 0, D = 0, K = 0;  // tokens, token size, classes (K: the null class)
  int64_t W = 0;                // window frames
  int64_t min_joints = 0;       // joints every skeleton has
  torch::Device device{torch::kCPU};

  train::StepResult operator()(std::mt19937_64& rng) {
    const int64_t B = opt.batch_size;
    const auto& train_refs = dataset.windows(data::Split::Train);
    std::uniform_int_distribution<size_t> pick(0, train_refs.size() - 1);
    std::uniform_real_distribution<double> unit(0.0, 1.0);
    std::vector<int64_t> rows;
    std::vector<data::WindowRef> refs;
    for (int64_t b = 0; b < B; ++b) {
      rows.push_back(static_cast<int64_t>(pick(rng)));
      refs.push_back(train_refs[static_cast<size_t>(rows.back())]);
    }
    auto z0 = z_all.index_select(0, torch::tensor(rows, torch::kInt64)).to(device);
    std::vector<int64_t> ts, cls;
    std::vector<bool> with_context;
    std::uniform_int_distribution<int64_t> pick_t(1, schedule.timesteps());
    for (int64_t b = 0; b < B; ++b) ts.push_back(pick_t(rng));
    auto eps = randn(rng, {B, C, D}).to(device);

    // Class (null when dropped or unlabelled) and partial-motion context.
    auto batch = data::make_batch(dataset, refs, ae.device);
    auto label = batch.labels.count(opt.label_kind) ? batch.labels.at(opt.label_kind).cpu() : torch::Tensor();
    for (int64_t b = 0; b < B; ++b) {
      int64_t y = label.defined() ? label[b].item<int64_t>() : -1;
      if (y < 0 || y >= K || unit(rng) < opt.class_drop) y = K;
      cls.push_back(y);
      with_context.push_back(unit(rng) >= opt.context_drop);
    }
    auto input = train::model_input(batch, codes);
    const ContextKind kind = reduce_to_context(input, rng, W, min_joints, ae.device);
    auto context = context_tokens(ae, input, with_context, stats, f_max, transform, C, D);
    std::vector<int64_t> mask_rows(with_context.begin(), with_context.end());
    auto context_mask = torch::tensor(mask_rows, torch::kInt64).to(torch::kBool).to(device);

    auto t = torch::tensor(ts, torch::kInt64).to(device);
    auto ab = schedule.alpha_bar(t).view({B, 1, 1});
    auto v = state->model->forward(q_sample(z0, eps, ab), t, torch::tensor(cls, torch::kInt64).to(device),
                                   context.to(device), context_mask);
    auto per_sample = (v - v_target(z0, eps, ab)).pow(2).mean({1, 2});
    train::StepResult r{(min_snr_v_weight(ab.view({B}), opt.min_snr_gamma) * per_sample).mean()};
    r.fields = {{"context", context_kind_name(kind)}};
    return r;
  }
};

}  // namespace

data::DatasetMeta diffusion_dataset_meta(const train::TrainedModel& ae, const std::string& label_kind,
                                         std::vector<data::Clip>& clips) {
  data::DatasetMeta meta = ae.meta;
  if (label_kind != kSkeletonLabel) return meta;
  std::set<std::string> names;
  for (const auto& s : ae.skeletons) names.insert(s.skeleton.name);
  meta.label_values[kSkeletonLabel].assign(names.begin(), names.end());
  for (auto& clip : clips) {
    clip.labels.erase(kSkeletonLabel);
    const train::SkeletonCodes* body = nullptr;
    for (const auto& s : ae.skeletons)
      if (s.skeleton.name == clip.skeleton.name && s.skeleton.same_topology(clip.skeleton)) body = &s;
    for (const auto& s : ae.skeletons)
      if (!body && s.skeleton.same_topology(clip.skeleton)) body = &s;
    if (body) clip.labels[kSkeletonLabel] = body->skeleton.name;
  }
  return meta;
}

torch::Tensor encode_window_tokens(train::TrainedModel& ae, const data::MotionDataset& dataset,
                                   const std::vector<data::WindowRef>& refs, bool phase_transform,
                                   int64_t batch_size) {
  torch::NoGradGuard no_grad;
  ae.model->eval();
  const auto codes = dataset_codes(ae, dataset);
  const double f_max = max_frequency(ae.config.model.latent_length);
  std::vector<torch::Tensor> parts;
  for (size_t first = 0; first < refs.size(); first += static_cast<size_t>(batch_size)) {
    auto batch = data::make_batch(dataset, slice(refs, first, static_cast<size_t>(batch_size)), ae.device);
    auto enc = ae.model->encode(train::model_input(batch, codes));
    parts.push_back(encoding_tokens(enc, f_max, phase_transform).to(torch::kCPU, torch::kFloat32));
  }
  if (parts.empty()) throw Error("no windows to encode");
  return torch::cat(parts, 0);
}

namespace {

// The statistics the run saved when it started, after checking that the
// windows of this resume encode to the same ones.
LatentStats saved_latent_stats_for(const fs::path& dir, const LatentStats& now) {
  LatentStats saved = load_latent_stats(dir);
  train::check_same_statistics(
      (dir / "latent_stats.json").string(), {{"mean", saved.mean, now.mean}, {"std", saved.std, now.std}},
      "the training windows encode to other latents than when this run started (its clips or its autoencoder "
      "changed); resume on the run's data, or start a new run");
  return saved;
}

// Checks the training options and fills what the autoencoder and the data
// decide: tokens (channels), token size, the class vocabulary.
void complete_config(DiffusionRunConfig& config, const train::TrainedModel& ae, const data::MotionDataset& dataset) {
  train::training_windows(dataset);  // throws when there are none
  const auto& opt = config.diffusion.train;
  opt.validate();
  auto& mc = config.diffusion.model;
  mc.tokens = ae.config.model.channels;
  mc.token_dim = ae.config.model.use_phase ? 4 : ae.config.model.latent_length;
  auto vocabulary = dataset.label_values().find(opt.label_kind);
  config.classes = vocabulary == dataset.label_values().end() ? std::vector<std::string>{} : vocabulary->second;
  mc.classes = static_cast<int64_t>(config.classes.size());
  mc.validate("diffusion config");
}

}  // namespace

DiffusionTrainResult train_diffusion(DiffusionRunConfig config, train::TrainedModel& ae,
                                     const data::MotionDataset& dataset, const fs::path& dir, torch::Device device,
                                     bool resume, const train::Reporting& reporting) {
  const std::vector<std::string> trained_classes = config.classes;
  complete_config(config, ae, dataset);
  // The class indices the checkpoint learned are the run's vocabulary: a
  // resume on data whose labels changed (a style renamed) must not remap them.
  if (resume && config.classes != trained_classes) {
    std::string names;
    for (const auto& name : trained_classes) names += (names.empty() ? "" : ", ") + name;
    throw Error("the data's '" + config.diffusion.train.label_kind + "' labels are not the " +
                std::to_string(trained_classes.size()) + " the run trained on (" + names + "); resume on the run's data");
  }
  const auto& train_refs = dataset.windows(data::Split::Train);
  auto& opt = config.diffusion.train;
  const auto& mc = config.diffusion.model;
  const bool use_phase = ae.config.model.use_phase;
  const bool transform = use_phase && opt.phase_transform;
  fs::create_directories(dir);

  reporting.say(format_text("encoding %zu train windows with %s", train_refs.size(), ae.dir.string().c_str()));
  auto raw = encode_window_tokens(ae, dataset, train_refs, transform);
  LatentStats stats = LatentStats::compute(raw);
  if (resume) stats = saved_latent_stats_for(dir, stats);
  auto z_all = stats.standardize(raw);  // [n, C, D] CPU

  torch::manual_seed(opt.seed);
  detail::DiffusionState state(mc);
  state->to(device);
  {
    torch::NoGradGuard no_grad;
    auto src = state->model->parameters();
    auto dst = state->ema->parameters();
    for (size_t i = 0; i < src.size(); ++i) dst[i].copy_(src[i]);
  }
  torch::optim::AdamW optimizer(state->model->parameters(),
                                torch::optim::AdamWOptions(opt.lr).weight_decay(opt.weight_decay).betas({0.9, 0.999}));
  // No validation: the diffusion loss on held-out windows says little; eval-gen scores samples.
  train::DriverOptions driver =
      train::driver_options_for(opt, 0, "train-diffusion", "diffusion training", dir / train::run_files::kCheckpoint,
                                dir / train::run_files::kLog);
  driver.reporting = reporting;
  driver.model_config = mc;
  const int64_t first_step = train::open_run_state(driver, *state, optimizer, device, resume);
  const bool writer = train::writes_run_files(driver);
  // On resume too: a resumed run records an extended step count.
  if (writer) save_diffusion_run_config(dir, config);
  if (!resume && writer) save_latent_stats(dir, stats);
  DiffusionTrainResult result;
  result.parameters = state->model->parameter_count();
  if (writer) reporting.say(format_text(
               "%s on %s latents (%s), %lld parameters, %lld tokens x %lld, %lld classes, %s",
               mc.preset.c_str(), use_phase ? "FunPhase" : "Function AE",
               transform ? "phase transform" : "no phase transform", static_cast<long long>(result.parameters),
               static_cast<long long>(mc.tokens), static_cast<long long>(mc.token_dim),
               static_cast<long long>(mc.classes),
               first_step > 0 ? ("resuming at step " + std::to_string(first_step)).c_str() : "from scratch"));

  const NoiseSchedule schedule(opt.timesteps, opt.beta_min, opt.beta_max);
  int64_t min_joints = dataset.max_joints();
  for (const auto& s : dataset.skeletons()) min_joints = std::min<int64_t>(min_joints, s.num_joints());
  DiffusionStep step{ae,        dataset,        opt,       state,    z_all,     stats,    schedule,
                           dataset_codes(ae, dataset), max_frequency(ae.config.model.latent_length),
                           transform, mc.tokens,      mc.token_dim, mc.classes, dataset.options().window_frames,
                           min_joints, device};
  const train::WarmupConstantSchedule lr_schedule{opt.lr, opt.warmup_steps};
  train::DriverHooks hooks;
  hooks.learning_rate = [&](int64_t s) { return lr_schedule.at(s); };
  hooks.after_update = [&](int64_t s) {
    return json{{"ema_decay", ema_update(*state->ema, *state->model, opt.ema_decay, s)}};
  };
  hooks.step = [&](int64_t, std::mt19937_64& rng) { return step(rng); };
  const train::DriverResult run = train::run_steps(driver, hooks, *state, optimizer, first_step);
  result.first_step = run.first_step;
  result.steps_done = run.steps_done;
  result.final_loss = run.recent_loss;
  if (!writer) return result;
  train::RunFolder(dir).write_metrics(
      json{{"step", opt.steps},
           {"final_loss", std::isfinite(result.final_loss) ? json(result.final_loss) : json(nullptr)},
           {"parameters", result.parameters},
           {"train_windows", train_refs.size()}});
  return result;
}

}  // namespace funphase::diffusion
