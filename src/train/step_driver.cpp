#include "funphase/train/step_driver.h"

#include <chrono>
#include <cmath>
#include <deque>
#include <fstream>
#include <limits>
#include <memory>
#include <numeric>

#include <torch/torch.h>

#include "funphase/core/atomic_file.h"
#include "funphase/core/error.h"
#include "funphase/core/progress.h"
#include "funphase/train/checkpoint.h"
#include "funphase/train/training_loop.h"

namespace funphase::train {
namespace {

using nlohmann::json;

bool due(int64_t done, int64_t every, int64_t steps) { return done == steps || (every > 0 && done % every == 0); }

std::vector<torch::Tensor> optimized_parameters(torch::optim::Optimizer& optimizer) {
  std::vector<torch::Tensor> params;
  for (auto& group : optimizer.param_groups()) {
    for (auto& p : group.params()) params.push_back(p);
  }
  return params;
}

void set_learning_rate(torch::optim::Optimizer& optimizer, double lr) {
  for (auto& group : optimizer.param_groups()) group.options().set_lr(lr);
}

// Global L2 norm of the gradients, clipped to `max_norm` when that is > 0.
// Computed either way: it is logged, and a non-finite one stops the run.
double gradient_norm(const std::vector<torch::Tensor>& params, double max_norm) {
  const double limit = max_norm > 0 ? max_norm : std::numeric_limits<double>::infinity();
  return torch::nn::utils::clip_grad_norm_(params, limit);
}

[[noreturn]] void diverged(const DriverOptions& o, int64_t step, const std::string& why) {
  throw Error(o.what + " diverged at step " + std::to_string(step) + " (" + why + ")");
}

// The first parameter or floating-point buffer of the model that holds a NaN
// or an infinity ("" when all are finite): such weights must never reach a
// checkpoint. (The optimizer's moments follow from finite gradients, and a
// moment that overflowed shows in the weights it updates.)
std::string first_non_finite(torch::nn::Module& model) {
  for (const auto& item : model.named_parameters())
    if (!torch::isfinite(item.value()).all().item<bool>()) return "parameter " + item.key();
  for (const auto& item : model.named_buffers())
    if (item.value().is_floating_point() && !torch::isfinite(item.value()).all().item<bool>())
      return "buffer " + item.key();
  return "";
}

// zero_grad, backward (unless the loss is already non-finite), the average
// over the group's processes, and the gradient norm (clipped when grad_clip >
// 0). Returns why the step must be skipped ("" when it may be taken); the
// gradients are zeroed again in that case. In a group a process whose loss is
// not finite sends NaN gradients, so that every process skips the step.
std::string backward_unless_non_finite(const torch::Tensor& total, double loss, const std::vector<torch::Tensor>& params,
                                       const DriverOptions& o, torch::optim::Optimizer& optimizer, double& grad_norm) {
  optimizer.zero_grad();
  const bool finite_loss = std::isfinite(loss);
  if (finite_loss) total.backward();
  if (o.group) {
    if (!finite_loss) ProcessGroup::poison_gradients(params);
    o.group->average_gradients(params);
  } else if (!finite_loss) {
    return "loss is not finite";
  }
  grad_norm = gradient_norm(params, o.grad_clip);
  if (std::isfinite(grad_norm)) return "";
  optimizer.zero_grad();
  if (!finite_loss) return "loss is not finite";
  return o.group ? "gradient norm, averaged over the processes, is not finite" : "gradient norm is not finite";
}

// In a group, every process compares its weights with the primary's before
// the primary writes them: replicas that drifted apart would make a
// checkpoint that no process computed.
void check_replicas_agree(const DriverOptions& o, torch::nn::Module& model, int64_t done) {
  if (!o.group || o.group->replicas_agree(model)) return;
  throw Error(o.what + ": after step " + std::to_string(done) +
              " the processes' weights differ from the primary's: the replicas diverged");
}

// The log.jsonl line of step `done` (1-based): what it computed, or why it
// was skipped (`skipped` non-empty). `extra` holds the after-update hook's
// fields, `seconds` the step's busy time.
json step_line(const DriverOptions& o, int world, int64_t done, double lr, const std::string& skipped, double loss,
               const StepResult& out, const json& extra, double grad_norm, double seconds) {
  json line = {{"step", done}, {"lr", lr}};
  if (o.group) line["processes"] = world;
  if (!skipped.empty()) {
    line["skipped"] = skipped;
    return line;
  }
  line["loss"] = loss;
  for (const auto& [name, value] : out.terms) line[name] = value.item<double>();
  line.update(out.fields);
  line.update(extra);
  line["grad_norm"] = grad_norm;
  line["step_time_s"] = seconds;
  line["windows_per_s"] = static_cast<double>(o.items_per_step * world) / seconds;
  return line;
}

// The display: the caller's callback, or a Progress bar on stderr.
class Reporter {
 public:
  Reporter(const DriverOptions& o, int64_t first_step) : o_(o), shown_(writes_run_files(o)) {
    if (shown_ && !o.reporting.progress && !o.reporting.quiet)
      bar_ = std::make_unique<Progress>(o.label, first_step, o.steps);
  }
  void operator()(const StepReport& r) {
    if (!shown_) return;
    if (o_.reporting.progress) {
      o_.reporting.progress(r);
      return;
    }
    if (!bar_) return;
    if (r.finished) {
      bar_->finish();
      return;
    }
    // "val -" until the run's first validation; after one its value, even
    // a non-finite one.
    char val[32] = "-";
    if (r.validated) std::snprintf(val, sizeof val, "%.4f", r.last_val_loss);
    char extra[128];
    std::snprintf(extra, sizeof extra, "loss %.4f val %s lr %.2e", r.loss, val, r.lr);
    bar_->update(r.step, extra);
  }

 private:
  const DriverOptions& o_;
  bool shown_;  // only the primary of a group shows progress
  std::unique_ptr<Progress> bar_;
};

}  // namespace

void Reporting::say(const std::string& line) const {
  if (note) note(line);
  else if (!quiet) std::fprintf(stderr, "%s\n", line.c_str());
}

void Reporting::warning(const std::string& message) const {
  if (warn) warn(message);
  else std::fprintf(stderr, "\nfunphase: warning: %s\n", message.c_str());
}

bool writes_run_files(const DriverOptions& o) { return !o.group || o.group->primary(); }

uint64_t rank_seed(uint64_t seed, int rank) {
  if (rank == 0) return seed;
  // splitmix64's finaliser of (seed, rank): neighbouring ranks and seeds far apart.
  uint64_t z = seed + 0x9E3779B97F4A7C15ull * static_cast<uint64_t>(rank);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}

double DriverResult::items_per_second() const {
  return steps_done > 0 && busy_seconds > 0 ? static_cast<double>(steps_done) * items_per_step / busy_seconds : 0.0;
}

void validate(const DriverOptions& o) {
  auto refuse = [&](const std::string& what) { throw Error(o.what + ": " + what); };
  if (o.steps < 1) refuse("steps must be >= 1 (got " + std::to_string(o.steps) + ")");
  if (o.items_per_step < 1) refuse("items per step must be >= 1");
  if (o.log_every < 0) refuse("log_every must be >= 0 (0: only the last step)");
  if (o.val_every < 0) refuse("val_every must be >= 0 (0: only after the last step)");
  if (o.checkpoint_every < 0) refuse("checkpoint_every must be >= 0 (0: only after the last step)");
  if (!std::isfinite(o.grad_clip)) refuse("grad_clip must be a finite number (<= 0: no clipping)");
}

int64_t open_run_state(const DriverOptions& o, torch::nn::Module& model, torch::optim::Optimizer& optimizer,
                       const torch::Device& device, bool resume) {
  const bool writer = writes_run_files(o);
  if (!resume) {
    if (!o.log.empty() && writer) write_text_atomically(o.log, "");
    return 0;
  }
  const int64_t step = load_checkpoint(o.checkpoint, model, &optimizer, device, o.model_config);
  if (step > o.steps) {
    throw Error(o.checkpoint.string() + " is at step " + std::to_string(step) + ", past the " +
                std::to_string(o.steps) + " steps asked for (--steps on --resume must be at least " +
                std::to_string(step) + ")");
  }
  if (!o.log.empty() && writer) truncate_log(o.log, step);
  return step;
}

namespace {

// Writes the checkpoint when one is due after `done` steps: never of weights
// that are not finite (the run stops instead, the last good file kept), and
// only once every replica holds the same weights.
void checkpoint_if_due(const DriverOptions& o, torch::nn::Module& model, torch::optim::Optimizer& optimizer,
                       bool log_open, int64_t done) {
  if (o.checkpoint.empty() || !due(done, o.checkpoint_every, o.steps)) return;
  const std::string bad = first_non_finite(model);
  if (!bad.empty())
    diverged(o, done - 1, bad + " is not finite; " + o.checkpoint.string() + " keeps the last finite weights");
  check_replicas_agree(o, model, done);
  if (!writes_run_files(o)) return;
  // The log up to here goes to disk with the checkpoint it will be cut back to.
  if (log_open) sync_file(o.log);
  save_checkpoint(o.checkpoint, model, &optimizer, done, o.model_config);
}

// What the loop counts: steps applied and skipped, busy time, recent losses.
struct StepTally {
  DriverResult result;
  std::deque<double> recent;
  int64_t skipped_in_a_row = 0;

  // A skipped step; more than o.max_skipped_steps in a row stop the run.
  void skipped(const DriverOptions& o, int64_t step, const std::string& bad, bool writer) {
    ++result.steps_skipped;
    if (++skipped_in_a_row > o.max_skipped_steps) {
      diverged(o, step, bad + (skipped_in_a_row > 1 ? " on " + std::to_string(skipped_in_a_row) + " steps in a row" : ""));
    }
    if (writer) o.reporting.warning(o.what + ": step " + std::to_string(step) + " skipped (" + bad + ")");
  }

  void applied(double loss, double seconds) {
    skipped_in_a_row = 0;
    result.busy_seconds += seconds;
    ++result.steps_done;
    result.last_loss = loss;
    recent.push_back(loss);
    if (recent.size() > 50) recent.pop_front();
  }
};

}  // namespace

DriverResult run_steps(const DriverOptions& o, const DriverHooks& hooks, torch::nn::Module& model,
                       torch::optim::Optimizer& optimizer, int64_t first_step) {
  validate(o);
  if (!hooks.step || !hooks.learning_rate) throw Error(o.what + ": the driver needs a step and a learning rate");
  const bool writer = writes_run_files(o);
  const int world = o.group ? o.group->world_size() : 1;
  const uint64_t seed = rank_seed(o.seed, o.group ? o.group->rank() : 0);
  StepTally tally;
  DriverResult& result = tally.result;
  result.first_step = first_step;
  result.items_per_step = o.items_per_step * world;
  result.recent_loss = result.last_loss = std::nan("");
  const auto params = optimized_parameters(optimizer);
  // Every replica starts from the primary's weights (a fresh run's are equal
  // by seed already; this makes it so whatever a trainer did).
  if (o.group) o.group->broadcast_from_primary(model);
  std::ofstream log;
  if (!o.log.empty() && writer) log.open(o.log, std::ios::app);
  Reporter report(o, first_step);
  double last_val = std::nan("");
  bool validated = false;
  model.train();
  for (int64_t step = first_step; step < o.steps; ++step) {
    const auto t0 = std::chrono::steady_clock::now();
    auto rng = step_rng(seed, step);
    StepResult out = hooks.step(step, rng);
    if (hooks.ahead && step + 1 < o.steps) hooks.ahead(step + 1, step_rng(seed, step + 1));
    const double loss = out.loss.item<double>();
    const double lr = hooks.learning_rate(step);
    set_learning_rate(optimizer, lr);
    double grad_norm = std::nan("");
    const std::string bad = backward_unless_non_finite(out.loss, loss, params, o, optimizer, grad_norm);
    json extra = json::object();
    double dt = 0;
    if (!bad.empty()) {
      // Skipped: the weights and the optimizer state stay as they were.
      tally.skipped(o, step, bad, writer);
    } else {
      optimizer.step();
      if (hooks.after_update) extra = hooks.after_update(step);
      dt = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      tally.applied(loss, dt);
    }
    const int64_t done = step + 1;

    // A skipped step always gets its line; validation and checkpoints keep
    // their cadence either way (the last step's included).
    // Only the primary validates and logs (its own windows' loss and terms).
    const bool log_now = writer && (!bad.empty() || due(done, o.log_every, o.steps));
    const bool val_now = writer && hooks.validate && due(done, o.val_every, o.steps);
    json line;
    if (log_now || val_now) line = step_line(o, world, done, lr, bad, loss, out, extra, grad_norm, dt);
    if (val_now) {
      json val = hooks.validate(done);
      model.train();
      if (val.contains("val_loss") && val["val_loss"].is_number()) {
        last_val = val["val_loss"].get<double>();
        validated = true;
      }
      line.update(val);
    }
    if (log.is_open() && !line.is_null()) {
      log << line.dump() << "\n";
      log.flush();
    }
    checkpoint_if_due(o, model, optimizer, log.is_open(), done);
    report({step, first_step, o.steps, loss, lr, last_val, false, validated});
  }
  report({o.steps - 1, first_step, o.steps, result.last_loss, 0, last_val, true, validated});
  const auto& recent = tally.recent;
  if (!recent.empty()) result.recent_loss = std::accumulate(recent.begin(), recent.end(), 0.0) / recent.size();
  return result;
}

}  // namespace funphase::train
