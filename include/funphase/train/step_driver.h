// The one optimisation loop of the project. Every trainer (autoencoder,
// DeepPhase, latent diffusion, controller, style classifier) hands it a step
// callback and its own state; the driver owns what they all share, so each
// option means the same everywhere:
//
//   per step   a generator drawn from (seed, step) for exact resume, the
//              learning rate from the trainer's schedule, zero_grad,
//              backward, the non-finite check (loss, then gradient norm: a
//              step where either is NaN or infinite is skipped with a
//              warning and a "skipped" log line, weights and optimizer state
//              untouched; more than max_skipped_steps in a row stop the
//              run), gradient
//              clipping (grad_clip <= 0: off), optimizer step, the
//              after-update hook (EMA)
//   cadence    a log.jsonl line every log_every steps, validation every
//              val_every steps, a checkpoint every checkpoint_every steps;
//              all three also after the last step; a checkpoint is written
//              only when every weight and optimizer tensor is finite (else
//              the run stops and the previous checkpoint stays), and is read
//              back before it replaces the previous one
//   resume     open_run_state() loads the checkpoint and cuts log.jsonl back
//              to it, so a killed run resumed reproduces the uninterrupted
//              one bit for bit
//   progress   reported through DriverOptions::reporting (callbacks for
//              progress, notes and warnings); without them, stderr
//   processes  with DriverOptions::group (data-parallel training over c10d,
//              runtime/process_group.h) every process runs this loop on its
//              own windows: the primary's weights are broadcast before the
//              first step, each step's gradients are averaged over the
//              processes after backward (so the non-finite check, clipping
//              and the optimizer step are the same everywhere), process r
//              draws from (seed mixed with r, step), and only the primary
//              validates, logs, reports and writes checkpoints, after every
//              process has checked that its weights are finite and equal
//              to the primary's
//
// Sketch (a model `net` with optimizer `opt`, a run folder `dir`):
//
//   train::DriverOptions o{.label = "train", .steps = 1000, .seed = 0, ...};
//   o.checkpoint = dir / "checkpoint.pt"; o.log = dir / "log.jsonl";
//   int64_t first = train::open_run_state(o, *net, opt, device, resume);
//   train::DriverHooks h;
//   h.learning_rate = [&](int64_t s) { return schedule.at(s); };
//   h.step = [&](int64_t s, std::mt19937_64& rng) { return train::StepResult{loss_of(batch(rng))}; };
//   train::run_steps(o, h, *net, opt, first);
#pragma once

#include <cstdint>
#include <filesystem>
#include <functional>
#include <memory>
#include <random>
#include <string>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>
#include <torch/nn/module.h>
#include <torch/optim/optimizer.h>
#include <torch/types.h>

#include "funphase/runtime/process_group.h"

namespace funphase::train {

// What one step computed.
struct StepResult {
  StepResult(torch::Tensor total = {}) : loss(std::move(total)) {}  // NOLINT: a loss is a result
  torch::Tensor loss;  // scalar to minimise (requires grad)
  // Named scalars for the log line (loss terms, mean frequency, ...): read
  // (.item()) on logged steps only, so an unlogged step pays nothing for them.
  std::vector<std::pair<std::string, torch::Tensor>> terms;
  // Plain values for the log line (e.g. {"context": "prefix"}).
  nlohmann::json fields = nlohmann::json::object();
};

// Where the driver is, for a progress display.
struct StepReport {
  int64_t step = 0;             // 0-based step just finished
  int64_t first_step = 0;       // where this invocation started (resumed runs: > 0)
  int64_t steps = 0;            // the run's total
  double loss = 0;              // this step's loss
  double lr = 0;                // this step's learning rate
  double last_val_loss = 0;     // latest validation's "val_loss" (NaN before one)
  bool finished = false;        // the last report of the run
  bool validated = false;       // a validation has run in this invocation (last_val_loss is its)
};

// Where a run's messages go. Every trainer takes one from its caller (the
// CLI passes callbacks that print with its own prefix) instead of printing;
// a member left empty falls back to stderr, so a library user who passes
// nothing still sees the run.
struct Reporting {
  std::function<void(const StepReport&)> progress;  // empty: a Progress bar on stderr
  std::function<void(const std::string&)> note;     // one line about the run (model, data, resume); empty: stderr
  std::function<void(const std::string&)> warn;     // empty: "funphase: warning: ..." on stderr
  bool quiet = false;  // with progress / note empty: neither bar nor notes (warnings still go out)

  void say(const std::string& line) const;        // a note, through `note` or to stderr
  void warning(const std::string& message) const;  // through `warn` or to stderr
};

struct DriverOptions {
  std::string label = "train";  // progress label ("train", "train-diffusion", ...)
  std::string what = "training";  // names the run in errors ("diffusion training diverged at step 7")
  int64_t steps = 0;            // the run's total optimizer steps (>= 1)
  int64_t items_per_step = 1;   // windows / frames per step: windows_per_s in the log
  int64_t log_every = 10;       // steps between log.jsonl lines (0: only the last)
  int64_t val_every = 0;        // steps between validations (0: only after the last step)
  int64_t checkpoint_every = 0; // steps between checkpoints (0: only after the last step)
  double grad_clip = 0;         // max global gradient norm; <= 0: no clipping
  uint64_t seed = 0;            // with the step, seeds each step's generator
  std::filesystem::path checkpoint;  // empty: no checkpoints
  std::filesystem::path log;         // empty: no log.jsonl
  Reporting reporting;          // where progress, notes and warnings go
  // The JSON the model was built from, stored in every checkpoint and
  // compared on resume (checkpoint.h); null: none.
  nlohmann::json model_config;
  // Non-finite steps that may be skipped in a row; one more stops the run
  // (0: stop at the first).
  int64_t max_skipped_steps = 5;
  // The data-parallel group this process trains in (null: one process).
  // items_per_step stays per process; the log's windows_per_s counts all.
  std::shared_ptr<ProcessGroup> group;
};

// Whether this process writes the run's files: true without a group, and on
// the group's primary (rank 0).
bool writes_run_files(const DriverOptions& o);

// The seed process `rank` of a data-parallel run draws its steps from: the
// run's own seed on the primary (so one process and the primary of many draw
// alike), a distinct mix of it on every other rank.
uint64_t rank_seed(uint64_t seed, int rank);

struct DriverHooks {
  // Required. Step `step` (0-based) of the run: build its batch from `rng`
  // (the same (seed, step) always gives the same draws) and return the loss.
  std::function<StepResult(int64_t step, std::mt19937_64& rng)> step;
  // Optional: called with the generator step `step` will be given (a copy)
  // once step `step - 1`'s hook has returned (its batch built, its forward
  // pass done), before that step's backward pass and optimizer step, so that
  // a trainer can draw and build step `step`'s batch on another thread
  // meanwhile (train/batch_prefetch.h). Not called for an invocation's
  // first step nor past the last.
  std::function<void(int64_t step, const std::mt19937_64& rng)> ahead;
  // Required. Learning rate of step `step`, set on every parameter group.
  std::function<double(int64_t step)> learning_rate;
  // Optional, after the optimizer step (an EMA update): fields for the log line.
  std::function<nlohmann::json(int64_t step)> after_update;
  // Optional: validation after `done` steps; fields for the log line. A
  // "val_loss" among them is shown by the progress display.
  std::function<nlohmann::json(int64_t done)> validate;
};

struct DriverResult {
  int64_t first_step = 0;      // the step this invocation started at
  int64_t steps_done = 0;      // optimizer steps taken by this invocation
  int64_t steps_skipped = 0;   // steps skipped for a non-finite loss or gradient
  double busy_seconds = 0;     // wall time inside steps (validation and checkpoints excluded)
  double recent_loss = 0;      // mean loss of the last (up to) 50 steps; NaN when none ran
  double last_loss = 0;        // the last step's loss; NaN when none ran
  int64_t items_per_step = 1;  // DriverOptions::items_per_step × the group's processes
  double items_per_second() const;  // items_per_step · steps_done / busy_seconds (0 when none ran)
};

// The driver's options from a trainer's options struct (any with steps,
// batch_size, log_every, checkpoint_every, grad_clip and seed members), its
// validation cadence (0: only after the last step) and its run folder's files.
template <class TrainerOptions>
DriverOptions driver_options_for(const TrainerOptions& opt, int64_t val_every, std::string label, std::string what,
                                 std::filesystem::path checkpoint, std::filesystem::path log) {
  DriverOptions d;
  d.label = std::move(label);
  d.what = std::move(what);
  d.steps = opt.steps;
  d.items_per_step = opt.batch_size;
  d.log_every = opt.log_every;
  d.val_every = val_every;
  d.checkpoint_every = opt.checkpoint_every;
  d.grad_clip = opt.grad_clip;
  d.seed = opt.seed;
  d.checkpoint = std::move(checkpoint);
  d.log = std::move(log);
  d.group = default_process_group();
  return d;
}

// Throws funphase::Error naming the option when `o` cannot drive a run
// (steps < 1, negative cadences, items_per_step < 1).
void validate(const DriverOptions& o);

// Prepares the run's state for the first step and returns it: resuming,
// loads `o.checkpoint` into `model` and `optimizer` (funphase::Error naming
// the file when missing or of another architecture) and keeps the log lines
// up to its step; a new run starts at 0 with an empty log. In a group every
// process loads the checkpoint and only the primary touches the log.
int64_t open_run_state(const DriverOptions& o, torch::nn::Module& model, torch::optim::Optimizer& optimizer,
                       const torch::Device& device, bool resume);

// Runs steps first_step .. o.steps-1 of the loop described above and
// returns what they did. `model` is what the checkpoint holds (with
// `optimizer` and the step); the gradients clipped are those of the
// optimizer's parameters.
// Throws funphase::Error ("<what> diverged at step N (...)") on a
// non-finite loss or gradient norm, before anything is stepped or saved.
DriverResult run_steps(const DriverOptions& o, const DriverHooks& hooks, torch::nn::Module& model,
                       torch::optim::Optimizer& optimizer, int64_t first_step);

}  // namespace funphase::train
