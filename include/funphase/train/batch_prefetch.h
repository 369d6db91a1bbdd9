// A training step's batch built on a second thread while the step before it
// runs its backward pass and optimizer step (TrainOptions::prefetch).
// Building a batch (each window cut from its clip, canonicalised, resampled
// when played at another speed, mirrored, forward kinematics) takes 4-17 ms
// of a 60-130 ms small-preset step on one core (bench_data's
// BM_TrainingBatch); with a core to spare that time leaves the step.
//
// What a step trains on does not change: the prefetched batch is drawn from
// a copy of the very generator the step will be given (DriverHooks::ahead),
// and take() hands it over only when the step's generator is in that state,
// leaving the generator where drawing would have left it. So a run with and
// without prefetching, or resumed at any step, draws the same windows,
// queries and dropout masks.
//
// Threads: the building thread only reads the dataset (const, shared) and
// uses no torch generator; its tensors carry no autograd history.
#pragma once

#include <condition_variable>
#include <exception>
#include <functional>
#include <mutex>
#include <optional>
#include <random>
#include <thread>
#include <vector>

#include <torch/types.h>

#include "funphase/data/batch.h"
#include "funphase/data/dataset.h"

namespace funphase::train {

// What `--prefetch auto` decides: a second thread pays where a GPU computes
// the steps (the CPU is otherwise idle), or where the usable CPUs
// (runtime::usable_cpus: affinity and cgroup quota) outnumber the torch
// threads of every training process on this machine, so that the building
// thread has a core of its own. One run at 1 thread on 2 CPUs: yes; two
// processes at 1 thread each on 2 CPUs, or one pinned to 1: no. All counts
// at least 1 (smaller values count as 1).
bool prefetch_pays(int usable_cpus, int threads_per_process, int processes, bool gpu);

class BatchPrefetcher {
 public:
  // How a step draws its windows from its generator (draw_training_windows).
  using Draw = std::function<std::vector<data::WindowRef>(std::mt19937_64& rng)>;

  // `dataset` and whatever `draw` refers to must outlive the prefetcher.
  // Disabled, every batch is built by take() on the caller's thread.
  BatchPrefetcher(const data::MotionDataset& dataset, Draw draw, torch::Device device, bool enabled);
  ~BatchPrefetcher();  // waits for a batch still being built
  BatchPrefetcher(const BatchPrefetcher&) = delete;
  BatchPrefetcher& operator=(const BatchPrefetcher&) = delete;

  // Starts drawing and building a batch from `rng` (a step's fresh
  // generator, copied) on the background thread, after waiting for one still
  // in flight; a batch built and not taken is dropped. Nothing when disabled.
  void start(const std::mt19937_64& rng);
  // The batch a step draws from `rng`, and `rng` advanced past the draw:
  // the one start() began from this same generator state if there is one
  // (waited for; an error it threw is rethrown here), else drawn and built
  // now. The same batch and generator state either way.
  data::Batch take(std::mt19937_64& rng);
  // The step driver's DriverHooks::ahead for this prefetcher: start() with
  // the next step's generator; empty when disabled, so that the driver does
  // not even derive that generator.
  std::function<void(int64_t step, const std::mt19937_64& rng)> ahead_hook();
  // Batches take() got from the background thread (for tests and logs).
  int64_t prefetched() const { return prefetched_; }

 private:
  struct Built {
    data::Batch batch;
    std::mt19937_64 rng;  // after the draw
  };
  Built build(std::mt19937_64 rng) const;
  void work();  // the building thread's loop

  const data::MotionDataset& dataset_;
  Draw draw_;
  torch::Device device_;
  bool enabled_;
  int64_t prefetched_ = 0;
  // One thread for the whole run (a thread a step would pay thread start-up
  // and allocator set-up each time). The fields below are guarded by mutex_.
  std::mutex mutex_;
  std::condition_variable changed_;
  std::optional<std::mt19937_64> job_;     // a generator to build from, not yet begun
  std::optional<std::mt19937_64> from_;    // the generator the batch in flight or ready started from
  std::optional<Built> ready_;
  std::exception_ptr error_;               // what building from `from_` threw
  bool stopping_ = false;
  std::thread worker_;
};

}  // namespace funphase::train
