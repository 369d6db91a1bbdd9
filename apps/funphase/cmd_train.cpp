// funphase train: fit a FunPhase (or Function AE) autoencoder, or the
// DeepPhase PAE baseline, on a motion folder.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>

#include "app_common.h"
#include "command.h"
#include "funphase/core/error.h"
#include "funphase/core/text.h"
#include "funphase/data/sources.h"
#include "funphase/runtime/process_group.h"
#include "funphase/runtime/runtime.h"
#include "funphase/data/cache.h"
#include "funphase/train/batch_prefetch.h"
#include "funphase/train/deepphase_run.h"
#include "funphase/train/run_folder.h"
#include "funphase/train/trainer.h"

namespace funphase::cli::cmd_train {
namespace {

// The paper's windows: one second (supp. 7.1: 60 frames at 60 fps, 30 at
// 30 fps for the Zoo).
constexpr double kDefaultWindowSeconds = 1.0;

struct TrainArgs {
  std::string config = "small";
  std::vector<std::string> data;  // --data, repeatable: folders, files, 'synthetic', manifests
  std::string out;
  bool resume = false;
  std::string init;  // --init RUN: fine-tune from that run's weights
  std::string joint_code;  // --joint-code: overrides the preset's
  bool function_ae = false;
  std::string model = "funphase";  // funphase, function-ae, deepphase
  std::string device = "cpu";
  std::string prefetch = "auto";  // --prefetch: on, off, auto (train/batch_prefetch.h)
  std::string format = "auto";
  std::string label_pattern;
  std::string cache_dir;
  bool no_cache = false;
  train::TrainOptions train;
  // window_frames 0: one model window (window_seconds, 1 s) at the data's rate.
  // stride 1: a training window may start on any frame; against every 10th
  // frame it cut the held-out Bandai Namco error from 4.03 to 3.80 cm in the
  // same 48,000 steps (docs/fidelity.md).
  data::DatasetOptions dataset = [] {
    data::DatasetOptions d;
    d.window_frames = 0;
    d.stride = 1;
    return d;
  }();
};

// A window of `seconds` at the rate the dataset will have: --fps, or (0)
// the first clip's own rate.
int64_t one_window(double seconds, const data::DatasetOptions& options, const std::vector<data::Clip>& clips) {
  const double rate = options.fps > 0 ? options.fps : (clips.empty() ? 30.0 : clips.front().fps);
  return std::max<int64_t>(2, std::llround(seconds * rate));
}

// Clips of several sources need one rate: a window of N frames must last as
// long on every skeleton.
void check_one_rate(const std::vector<data::DataSource>& sources, const data::DatasetOptions& options,
                    const std::vector<data::Clip>& clips) {
  if (options.fps > 0 || sources.size() < 2) return;
  for (const auto& c : clips) {
    if (std::abs(c.fps - clips.front().fps) > 1e-9) {
      throw Error("the data sources are at different frame rates (" + clips.front().name + " " +
                  format_text("%g", clips.front().fps) + " fps, " + c.name + " " + format_text("%g", c.fps) +
                  " fps): pass --fps to train them at one rate (the paper uses 30 for the Zoo)");
    }
  }
}

// `model`: the FunPhase model to be trained (nullptr for DeepPhase), whose
// joint code must suit the skeletons; checked before anything is said.
data::MotionDataset load_dataset(const TrainArgs& a, const std::vector<data::DataSource>& sources,
                                 data::DatasetOptions& options, double window_seconds,
                                 const nn::FunPhaseConfig* model = nullptr) {
  data::CacheOptions cache;
  cache.dir = a.cache_dir;
  cache.enabled = !a.no_cache;
  const bool speak = primary_process();
  std::vector<std::string> lines;  // said once the sources are known to fit together
  auto loaded = data::load_sources(sources, cache, [&lines](const std::string& line) { lines.push_back(line); });
  check_one_rate(sources, options, loaded.clips);
  if (model && !a.resume) {
    std::vector<motion::Skeleton> skeletons;  // one of each topology: all the check needs
    for (const auto& c : loaded.clips) {
      bool known = false;
      for (const auto& s : skeletons) known = known || s.same_topology(c.skeleton);
      if (!known) skeletons.push_back(c.skeleton);
    }
    train::check_joint_code(*model, skeletons);
  }
  for (const auto& line : lines)
    if (speak) std::fprintf(stderr, "funphase train: %s\n", line.c_str());
  if (const auto group = default_process_group(); group && speak) {
    std::fprintf(stderr, "funphase train: %d processes, data-parallel (c10d Gloo), %lld windows a step each\n",
                 group->world_size(), static_cast<long long>(a.train.batch_size));
  }
  if (options.window_frames == 0) {
    options.window_frames = one_window(window_seconds, options, loaded.clips);
    if (speak) std::fprintf(stderr, "funphase train: windows of %lld frames (%.2g s)\n",
                 static_cast<long long>(options.window_frames), window_seconds);
  }
  return data::MotionDataset(std::move(loaded.clips), options);
}

void print_result(const TrainArgs& a, const train::TrainResult& result) {
  if (!primary_process()) return;
  if (result.val.windows == 0) {  // e.g. a 4-clip set whose val share rounds to no clip
    std::printf("trained %lld steps (%.1f windows/s); validation: none (no validation windows)\n",
                static_cast<long long>(result.steps_done), result.windows_per_second);
  } else {
    std::printf("trained %lld steps (%.1f windows/s); validation: position %.2f cm, rotation %.4f rad\n",
                static_cast<long long>(result.steps_done), result.windows_per_second, result.val.position_error_cm,
                result.val.rotation_error_rad);
  }
  std::printf("run folder: %s\n", a.out.c_str());
}

// Training processes on this machine: LOCAL_WORLD_SIZE as torchrun and
// --nproc set it (runtime/process_group.h), else 1.
int local_processes() {
  const char* value = std::getenv("LOCAL_WORLD_SIZE");
  const int n = value ? std::atoi(value) : 1;
  return n > 0 ? n : 1;
}

// --prefetch auto: train::prefetch_pays for this process. Two runs started
// side by side (unpinned) cannot see each other and would each take a second
// thread on the other's core.
bool prefetch_batches(const std::string& mode, const torch::Device& device) {
  if (mode == "on") return true;
  if (mode == "off") return false;
  return train::prefetch_pays(usable_cpus(), thread_count(), local_processes(), device.is_cuda());
}

// What the batches will do, and for --prefetch auto's "off" why: a user who
// pinned a run or started --nproc sees the choice was made for them.
void say_prefetch(bool on, const std::string& mode) {
  if (!primary_process()) return;
  if (on) {
    std::fprintf(stderr, "funphase train: every step's batch after the first is built on a second thread while the "
                         "step before runs backward (--prefetch off: in the step)\n");
  } else if (mode == "auto") {
    std::fprintf(stderr,
                 "funphase train: every step builds its batch itself (--prefetch auto: %d usable CPU(s), none to spare "
                 "beside %d torch thread(s) x %d process(es); --prefetch on to use a second thread anyway)\n",
                 usable_cpus(), thread_count(), local_processes());
  }
}

void refuse_existing(const TrainArgs& a, train::RunKind kind) {
  train::RunFolder(a.out).check_open(kind, false);
  if (a.data.empty()) throw Error("--data is required (a folder of BVH files, 'synthetic', or a manifest .json)");
}

// --steps on --resume: the trainer records the new total in config.json.
void extend_steps(const TrainArgs& a, train::TrainOptions& saved) {
  saved.steps = extended_steps("train", a.train.steps, saved.steps);
}

// The DeepPhase PAE baseline (train/deepphase_run.h).
int run_deepphase(const TrainArgs& a, const CLI::App& sub) {
  if (sub.count("--dropout"))
    throw Error("--dropout: DeepPhase's Periodic Autoencoder has no transformer blocks to drop");
  train::DeepPhaseRunConfig config;
  if (a.resume) {
    config = train::load_deepphase_run_config(a.out);
    if (sub.count("--steps")) extend_steps(a, config.train);
  } else {
    refuse_existing(a, train::RunKind::DeepPhase);
    // "small" / "tiny" pick configs/deepphase_small.json / deepphase_tiny.json.
    config.model = nn::load_deepphase_preset(a.config);
    config.train = a.train;
    config.sources = data::resolve_sources(data::sources_from_arguments(a.data, a.format, a.label_pattern));
    config.dataset = a.dataset;
    if (config.dataset.window_frames != 0 && config.dataset.window_frames < 4) {
      throw Error("--window must be at least 4 frames for the DeepPhase FFT layer");
    }
  }
  auto device = training_device(a.device);
  config.train.prefetch = prefetch_batches(a.prefetch, device);  // not saved: chosen by each invocation
  auto dataset = load_dataset(a, config.sources, config.dataset, kDefaultWindowSeconds);
  say_prefetch(config.train.prefetch, a.prefetch);
  print_result(a, train::train_deepphase(config, dataset, a.out, device, a.resume, command_reporting("train")));
  return 0;
}

int run_train(const TrainArgs& a, const CLI::App& sub) {
  if (a.function_ae && a.model == "deepphase") throw Error("--function-ae and --model deepphase exclude each other");
  if (!a.init.empty() && a.resume) throw Error("--init starts a new run; --resume continues one: give one of them");
  const bool deepphase = a.resume ? train::RunFolder(a.out).kind() == train::RunKind::DeepPhase : a.model == "deepphase";
  if (a.resume) train::RunFolder(a.out).check_open(deepphase ? train::RunKind::DeepPhase : train::RunKind::Autoencoder, true);
  if (deepphase) {
    return run_deepphase(a, sub);
  }
  train::RunConfig config;
  if (a.resume) {
    config = train::load_run_config(a.out);
    if (sub.count("--dropout"))
      throw Error(format_text("--dropout: a resumed run keeps the dropout it was started with (%g)",
                              config.train.dropout));
    if (sub.count("--steps")) extend_steps(a, config.train);  // a resumed run may be extended
  } else {
    refuse_existing(a, train::RunKind::Autoencoder);
    if (!a.init.empty()) {
      if (sub.count("--config") || a.function_ae || a.model != "funphase")
        throw Error("--init takes the model of " + a.init + "; leave out --config, --model and --function-ae");
      config.model = train::load_run_config(a.init).model;
      config.init_run = std::filesystem::absolute(a.init).lexically_normal().string();
      config.init_fingerprint = train::run_fingerprint(config.init_run);
    } else {
      config.model = nn::load_preset(a.config);
    }
    if (a.function_ae || a.model == "function-ae") config.model.use_phase = false;
    if (!a.joint_code.empty()) {
      if (!a.init.empty() && a.joint_code != config.model.joint_code)
        throw Error("--joint-code " + a.joint_code + ": the --init run's model uses " + config.model.joint_code);
      config.model.joint_code = a.joint_code;
      config.model.validate("--joint-code");
    }
    config.train = a.train;
    config.sources = data::resolve_sources(data::sources_from_arguments(a.data, a.format, a.label_pattern));
    config.dataset = a.dataset;
    if (config.dataset.window_frames != 0 && config.dataset.window_frames < 2) {
      throw Error("--window must be at least 2 frames");
    }
  }
  auto device = training_device(a.device);
  config.train.prefetch = prefetch_batches(a.prefetch, device);  // not saved: chosen by each invocation
  auto dataset = load_dataset(a, config.sources, config.dataset, config.model.window_seconds, &config.model);
  say_prefetch(config.train.prefetch, a.prefetch);
  print_result(a, train::train_autoencoder(config, dataset, a.out, device, a.resume, command_reporting("train")));
  return 0;
}

// What to train on what, where: model, data, run folder, device, cache.
void add_run_options(CLI::App& sub, TrainArgs* a) {
  sub.add_option("--config", a->config,
                 "model preset (tiny, small, paper; with --model deepphase: deepphase_tiny, deepphase_small) or a JSON file")
      ->capture_default_str();
  sub.add_option("--model", a->model,
                 "funphase, function-ae (no phase layer) or deepphase (DeepPhase's Periodic Autoencoder baseline)")
      ->check(CLI::IsMember({"funphase", "function-ae", "deepphase"}))
      ->capture_default_str();
  sub.add_option("--data", a->data,
                 "folder (or file) of BVH motion, 'synthetic', or a manifest .json of sources; repeat it to train one "
                 "model on several skeletons (docs/multi-skeleton.md)");
  sub.add_option("--out", a->out, "run folder to write")->required();
  sub.add_flag("--resume", a->resume, "continue the run in --out from its last checkpoint");
  sub.add_option("--init", a->init,
                 "fine-tune: start from this FunPhase run's weights and model (a fresh optimizer and schedule), "
                 "e.g. on a skeleton it never saw");
  sub.add_option("--joint-code", a->joint_code,
                 "laplacian (one skeleton) or heat (heat diffusion, for several skeletons: supp. 7.1); default: the preset's")
      ->check(CLI::IsMember({"laplacian", "heat"}));
  sub.add_flag("--function-ae", a->function_ae, "train the Function AE ablation (same as --model function-ae)");
  sub.add_option("--device", a->device, "cpu, cuda, cuda:N or auto")->capture_default_str();
  sub.add_option("--prefetch", a->prefetch,
                 "build each step's batch on a second thread while the step before runs backward: on, off, or auto (on "
                 "where the process may use more CPUs than --threads times the training processes on this machine, "
                 "or trains on a GPU); the same batches either way")
      ->check(CLI::IsMember({"auto", "on", "off"}))
      ->capture_default_str();
  sub.add_option("--format", a->format, "auto, bandai, 100style, dog, generic, synthetic (every --data folder)")
      ->capture_default_str();
  sub.add_option("--label-pattern", a->label_pattern, "generic folders: regex with one capture group for the label");
  sub.add_option("--cache-dir", a->cache_dir, "where parsed datasets are cached");
  sub.add_flag("--no-cache", a->no_cache, "always parse the BVH files");
}

// The optimizer's schedule and what each step decodes, sees and weighs.
void add_recipe_options(CLI::App& sub, TrainArgs* a) {
  sub.add_option("--steps", a->train.steps, "optimizer steps")->capture_default_str();
  sub.add_option("--batch-size", a->train.batch_size, "windows per step")->capture_default_str();
  sub.add_option("--lr", a->train.lr, "AdamW peak learning rate")->capture_default_str();
  sub.add_option("--warmup", a->train.warmup_steps, "warm-up steps")->capture_default_str();
  sub.add_option("--weight-decay", a->train.weight_decay,
                 "AdamW decoupled weight decay, on every parameter (each step multiplies weights by 1 - lr * this)")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  sub.add_option("--seed", a->train.seed, "seed for initialisation and sampling")->capture_default_str();
  sub.add_option("--precision", a->train.precision,
                 "fp32, or bf16: the network's forward pass under autocast, losses and optimizer in fp32")
      ->check(CLI::IsMember({"fp32", "bf16"}))
      ->capture_default_str();
  sub.add_option("--val-every", a->train.val_every, "steps between validations")->capture_default_str();
  sub.add_option("--checkpoint-every", a->train.checkpoint_every, "steps between checkpoints")->capture_default_str();
  sub.add_option("--query-times", a->train.query_time_fraction, "share of frames decoded per step")->capture_default_str();
  sub.add_option("--query-joints", a->train.query_joint_fraction, "share of joints decoded per step")->capture_default_str();
  sub.add_option("--input-times", a->train.input_time_fraction_min,
                 "lowest share of a window's frames the encoder sees per step (1: always the whole window)")
      ->check(CLI::Range(0.0, 1.0))
      ->capture_default_str();
  sub.add_option("--input-whole", a->train.input_whole_window_share,
                 "share of steps whose encoder sees the whole window regardless of --input-times")
      ->check(CLI::Range(0.0, 1.0))
      ->capture_default_str();
  sub.add_option("--speed-augment", a->train.speed_augment,
                 "play each training window at a random speed in [1-A, 1+A] (0: as recorded)")
      ->check(CLI::Range(0.0, 0.49))
      ->capture_default_str();
  sub.add_option("--mirror", a->train.mirror_augment,
                 "share of training windows shown as their left-right mirror image (0: as recorded; 0.5: "
                 "each motion and its mirror image equally often); joint names must say their side")
      ->check(CLI::Range(0.0, 1.0))
      ->capture_default_str();
  sub.add_option("--dropout", a->train.dropout,
                 "residual dropout in [0, 1) in every transformer block of the FunPhase network, training steps only "
                 "(0: none)")
      ->capture_default_str();
  sub.add_option("--continuous-times", a->train.continuous_query_times,
                 "decode at random times between frames against interpolated truth (1) or at frames (0)")
      ->capture_default_str();
  sub.add_option("--w-rotation", a->train.weights.rotation, "loss weight of the geodesic rotation term")
      ->check(CLI::NonNegativeNumber)->capture_default_str();
  sub.add_option("--w-root", a->train.weights.root, "loss weight of the normalised root MSE")
      ->check(CLI::NonNegativeNumber)->capture_default_str();
  sub.add_option("--w-fk", a->train.weights.fk, "loss weight of the FK joint position MSE (m^2)")
      ->check(CLI::NonNegativeNumber)->capture_default_str();
  sub.add_option("--w-foot", a->train.weights.foot, "loss weight of the foot sliding and penetration term")
      ->check(CLI::NonNegativeNumber)->capture_default_str();
  sub.add_option("--w-velocity", a->train.weights.velocity,
                 "loss weight of the joint velocity error between consecutive queries ((m/s)^2; 0 = off)")
      ->check(CLI::NonNegativeNumber)->capture_default_str();
  sub.add_option("--w-phase", a->train.weights.phase,
                 "loss weight of phase consistency: each channel's shift advances with its frequency between a "
                 "window and the same clip moved by up to half a window (FunPhase; 0 = off)")
      ->check(CLI::NonNegativeNumber)->capture_default_str();
}

// Windows and the train/val/test split.
void add_dataset_options(CLI::App& sub, TrainArgs* a) {
  sub.add_option("--fps", a->dataset.fps, "resample clips to this rate (0 keeps each clip's)")->capture_default_str();
  sub.add_option("--window", a->dataset.window_frames, "frames per window (0: one second at the data's rate)")
      ->capture_default_str();
  sub.add_option("--stride", a->dataset.stride, "frames between training window starts")->capture_default_str();
  sub.add_option("--split-seed", a->dataset.seed, "seed of the train/val/test split")->capture_default_str();
  sub.add_option("--val-fraction", a->dataset.val_fraction, "share of clips (or of each clip's frames) for validation")
      ->check(CLI::Range(0.0, 0.95))
      ->capture_default_str();
  sub.add_option("--test-fraction", a->dataset.test_fraction, "share of clips (or of each clip's frames) held out for test")
      ->check(CLI::Range(0.0, 0.95))
      ->capture_default_str();
  sub.add_flag("--split-in-time", a->dataset.split_in_time,
               "split every clip in time (train, then val, then test frames) instead of holding out whole clips");
}

std::function<int()> setup(CLI::App& sub) {
  auto a = std::make_shared<TrainArgs>();
  add_run_options(sub, a.get());
  add_recipe_options(sub, a.get());
  add_dataset_options(sub, a.get());
  return [a, &sub] { return run_train(*a, sub); };
}

}  // namespace

FUNPHASE_DATA_PARALLEL_COMMAND("train", "Train a FunPhase autoencoder (or the Function AE / DeepPhase baselines)", 30, setup);

}  // namespace funphase::cli::cmd_train
