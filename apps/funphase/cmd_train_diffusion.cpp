// funphase train-diffusion: fit the phase-manifold diffusion model on the
// frozen encodings of an autoencoder run (paper §4.2, supp. §7.2).
#include <cstdio>

#include "app_common.h"
#include "command.h"
#include "funphase/core/error.h"
#include "funphase/runtime/runtime.h"
#include "funphase/data/cache.h"
#include "funphase/diffusion/trainer.h"
#include "funphase/train/run_folder.h"

namespace funphase::cli::cmd_train_diffusion {
namespace {

struct TrainDiffusionArgs {
  std::string ae, out, config = "small", device = "cpu", cache_dir, condition;
  std::vector<std::string> data;
  bool resume = false, no_cache = false, no_phase_transform = false;
  int64_t steps = 0, batch_size = 0, checkpoint_every = 0;
  double lr = 0;
  uint64_t seed = 0;
};

int run(const TrainDiffusionArgs& a, const CLI::App& sub) {
  diffusion::DiffusionRunConfig config;
  namespace fs = std::filesystem;
  train::RunFolder(a.out).check_open(train::RunKind::Diffusion, a.resume);
  if (a.resume) {
    for (const char* fixed : {"--ae", "--data", "--condition", "--config"}) {
      if (sub.count(fixed)) throw Error(std::string(fixed) + " is fixed when the run was created; --resume continues it as configured");
    }
    config = diffusion::load_diffusion_run_config(a.out);
    if (sub.count("--steps")) {  // a resumed run may be extended
      config.diffusion.train.steps = extended_steps("train-diffusion", a.steps, config.diffusion.train.steps);
    }
  } else {
    if (a.ae.empty()) throw Error("--ae is required (the autoencoder run to diffuse in)");
    config.diffusion = diffusion::load_diffusion_preset(a.config);
    apply_shared_train_flags(a, sub, config.diffusion.train);
    if (a.no_phase_transform) config.diffusion.train.phase_transform = false;
    if (!a.condition.empty()) config.diffusion.train.label_kind = a.condition == "skeleton" ? diffusion::kSkeletonLabel : "style";
    config.ae_run = fs::absolute(a.ae).lexically_normal().string();
    config.ae_fingerprint = train::run_fingerprint(config.ae_run);
  }
  auto device = training_device(a.device);
  const bool speak = primary_process();
  auto ae = train::load_trained_model(config.ae_run, device);
  if (!a.resume) {
    // Every source of the autoencoder unless --data names some (each read
    // with that source's format and labels when it is one of them).
    config.sources.clear();
    if (a.data.empty()) config.sources = ae.config.sources;
    for (const auto& d : a.data) config.sources.push_back(data::source_for(ae.config.sources, d, config.ae_run));
    config.sources = data::resolve_sources(config.sources);
  }
  data::CacheOptions cache;
  cache.dir = a.cache_dir;
  cache.enabled = !a.no_cache;
  auto clips = data::load_sources(config.sources, cache, [speak](const std::string& line) {
                 if (speak) std::fprintf(stderr, "funphase train-diffusion: %s\n", line.c_str());
               }).clips;
  const auto meta = diffusion::diffusion_dataset_meta(ae, config.diffusion.train.label_kind, clips);
  data::MotionDataset dataset(std::move(clips), ae.meta.options, &meta);
  auto result = diffusion::train_diffusion(config, ae, dataset, a.out, device, a.resume, command_reporting("train-diffusion"));
  if (!speak) return 0;
  std::printf("trained %lld diffusion steps (%lld parameters); mean loss of the last steps %.4f\n",
              static_cast<long long>(result.steps_done), static_cast<long long>(result.parameters), result.final_loss);
  std::printf("diffusion run folder: %s\n", a.out.c_str());
  return 0;
}

std::function<int()> setup(CLI::App& sub) {
  auto a = std::make_shared<TrainDiffusionArgs>();
  sub.add_option("--ae", a->ae, "autoencoder run folder (FunPhase or Function AE)");
  sub.add_option("--data", a->data, "motion folder, or 'synthetic'; repeatable (default: every source of the autoencoder)");
  sub.add_option("--condition", a->condition,
                 "what the class is: style (the style labels) or skeleton (each source's body, the paper's species "
                 "conditioning on the Zoo); default: the preset's")
      ->check(CLI::IsMember({"style", "skeleton"}));
  sub.add_option("--out", a->out, "diffusion run folder to write")->required();
  sub.add_option("--config", a->config, "diffusion preset (tiny, small, paper) or a JSON file")->capture_default_str();
  sub.add_flag("--resume", a->resume, "continue the run in --out from its last checkpoint");
  sub.add_flag("--no-phase-transform", a->no_phase_transform,
               "diffuse the raw (s, a, f, b) instead of Eq. 9 (the paper's Table 6 ablation)");
  sub.add_option("--steps", a->steps, "optimizer steps (default: the preset's)");
  sub.add_option("--batch-size", a->batch_size, "windows per step (default: the preset's)");
  sub.add_option("--lr", a->lr, "AdamW learning rate (default: the preset's)");
  sub.add_option("--seed", a->seed, "seed for initialisation and sampling (default: the preset's)");
  sub.add_option("--checkpoint-every", a->checkpoint_every, "steps between checkpoints (default: the preset's)");
  sub.add_option("--device", a->device, "cpu, cuda, cuda:N or auto")->capture_default_str();
  sub.add_option("--cache-dir", a->cache_dir, "where parsed datasets are cached");
  sub.add_flag("--no-cache", a->no_cache, "always parse the BVH files");
  return [a, &sub] { return run(*a, sub); };
}

}  // namespace

FUNPHASE_DATA_PARALLEL_COMMAND("train-diffusion", "Train the phase-manifold diffusion model on an autoencoder run", 50, setup);

}  // namespace funphase::cli::cmd_train_diffusion
