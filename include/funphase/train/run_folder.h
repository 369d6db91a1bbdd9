// A run folder: what every training command writes, one layout for the
// autoencoder (FunPhase, Function AE), DeepPhase, diffusion and controller
// runs, so that every command opens any of them the same way and refuses the
// wrong one with the same message.
//
//   RUN/config.json      {"kind": "autoencoder" | "deepphase" | "diffusion" | "controller",
//                         "format_version": 1,
//                         "parent": {"run", "fingerprint", "use"}   (only for a run built on another)
//                         ... the kind's own keys (train/run.h, train/deepphase_run.h,
//                         diffusion/trainer.h, control/controller_run.h)}
//   RUN/log.jsonl        one JSON object per logged step (train/step_driver.h)
//   RUN/checkpoint.pt    model + optimizer + step, written atomically, with the portable
//                        weights beside it as checkpoint.safetensors (train/checkpoint.h)
//   RUN/metrics.json     what the trainer measured at the end
//   RUN/...              the kind's own files (dataset_meta.json, skeletons.json,
//                        latent_stats.json, start_states.json)
//
// Folders written before this header existed (format version 0) open too:
// their kind is read from the marker each trainer wrote then ("model_kind":
// "deepphase"; "format": "funphase-diffusion-run" / "funphase-controller-run";
// none for an autoencoder) and their parent from "init" (a fine-tuned
// autoencoder) or "ae_run" / "ae_fingerprint" (diffusion, controller).
#pragma once

#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>

#include <nlohmann/json.hpp>

namespace funphase::train {

enum class RunKind { Autoencoder, DeepPhase, Diffusion, Controller };

// "autoencoder", "deepphase", "diffusion", "controller": the config.json value.
const char* run_kind_name(RunKind kind);
// What a person reads: "an autoencoder run", "a DeepPhase run", ...
std::string run_kind_phrase(RunKind kind);

// The newest layout this build writes and reads; a folder of a newer one is
// refused (a newer funphase wrote it) instead of being half understood.
inline constexpr int64_t kRunFormatVersion = 1;

namespace run_files {
inline constexpr const char* kConfig = "config.json";
inline constexpr const char* kLog = "log.jsonl";
inline constexpr const char* kCheckpoint = "checkpoint.pt";
inline constexpr const char* kMetrics = "metrics.json";
}  // namespace run_files

// What a child run needs of the run it was built from.
enum class ParentUse {
  // Started from its weights (fine-tuning): a record of where the run came
  // from; the child does not need the parent afterwards.
  InitialWeights,
  // Reads the parent's encoder whenever it is used (diffusion on its latents,
  // a controller on its phases): the parent must not change under it, so its
  // fingerprint is checked each time the child is opened.
  Encoder,
};

// The use a kind's parent has, which config.json records as "use": an
// autoencoder's is its starting point (--init), a diffusion or controller
// run's is its encoder; a DeepPhase run has none (nullopt).
std::optional<ParentUse> parent_use_of(RunKind kind);

// The parent of a run; what it is used for follows from the child's kind
// (parent_use_of).
struct ParentRun {
  std::string run;          // the parent's folder, absolute, as given when the child was created
  std::string fingerprint;  // run_fingerprint(run) at creation ("" in runs written before fingerprints)
  bool empty() const { return run.empty(); }
};

// A run's config.json split into what every run has and what its kind adds.
struct RunConfigFile {
  RunKind kind = RunKind::Autoencoder;
  int64_t format_version = kRunFormatVersion;  // 0: written before this header
  ParentRun parent;                            // empty() for a run built on none
  nlohmann::json body = nlohmann::json::object();  // the kind's own keys (header and old markers removed)
};

class RunFolder {
 public:
  explicit RunFolder(std::filesystem::path dir) : dir_(std::move(dir)) {}

  const std::filesystem::path& dir() const { return dir_; }
  std::filesystem::path config_path() const { return dir_ / run_files::kConfig; }
  std::filesystem::path log_path() const { return dir_ / run_files::kLog; }
  std::filesystem::path checkpoint_path() const { return dir_ / run_files::kCheckpoint; }
  std::filesystem::path metrics_path() const { return dir_ / run_files::kMetrics; }
  std::filesystem::path file(const std::string& name) const { return dir_ / name; }
  bool has_checkpoint() const;

  // The kind config.json names; nullopt when there is no readable
  // config.json or it names no kind this build knows. Never throws.
  std::optional<RunKind> kind() const;

  // Reads config.json. Throws funphase::InputError naming the folder or the
  // file when either is missing, the JSON is malformed, the header is wrong
  // (unknown kind, a format version newer than kRunFormatVersion, a parent
  // whose use is not the kind's), or the run is not of kind `expected`
  // ("RUN/config.json: a DeepPhase run, not an autoencoder run (train one
  // with funphase train)"). A parent of use Encoder has its fingerprint
  // checked (check_parent_run; funphase::Error naming config.json).
  RunConfigFile read_config(RunKind expected) const;

  // Writes config.json atomically: the header of `file` (at
  // kRunFormatVersion whatever file.format_version says) at the top, then its
  // body's keys, the parent with the use its kind gives it. Throws
  // funphase::Error when the body is not an object or holds a header key, or
  // when a kind without parents (DeepPhase) is given one. Creates the folder.
  void write_config(const RunConfigFile& file) const;

  // Writes metrics.json atomically (pretty-printed).
  void write_metrics(const nlohmann::json& metrics) const;

  // What a training command checks before it touches --out. Without
  // `resume`: refuses a folder that already holds a checkpoint ("already
  // holds a trained <kind> run; pass --resume to continue it, or choose
  // another --out"). With `resume`: the folder must hold a checkpoint and a
  // config.json of kind `kind`. Either way a config.json that is there but
  // cannot be read is refused as read_config would. Throws funphase::Error
  // naming the folder or the file.
  void check_open(RunKind kind, bool resume) const;

 private:
  std::filesystem::path dir_;
};

// A fingerprint of a trained run's weights: a checksum of its checkpoint.pt,
// as 16 hex digits. A run built on another records the parent's when it is
// created. Throws funphase::Error naming the folder when it has no checkpoint.
std::string run_fingerprint(const std::filesystem::path& run_dir);

// Throws funphase::Error naming `child_config`, `parent_run` and both
// fingerprints when `recorded` is not empty and differs from the parent's
// fingerprint now (the run was retrained or replaced under its child), and
// naming `child_config` when the parent has no checkpoint any more.
void check_parent_run(const std::filesystem::path& child_config, const std::filesystem::path& parent_run,
                      const std::string& recorded);

// One JSON file of a run folder, parsed. Throws funphase::InputError naming
// the file when it is missing or not valid JSON.
nlohmann::json read_run_json(const std::filesystem::path& path);

}  // namespace funphase::train
