#include "funphase/train/batch_prefetch.h"

#include <algorithm>
#include <utility>

#include <torch/torch.h>

namespace funphase::train {

bool prefetch_pays(int usable_cpus, int threads_per_process, int processes, bool gpu) {
  if (gpu) return true;
  return std::max(usable_cpus, 1) > std::max(threads_per_process, 1) * std::max(processes, 1);
}

BatchPrefetcher::BatchPrefetcher(const data::MotionDataset& dataset, Draw draw, torch::Device device, bool enabled)
    : dataset_(dataset), draw_(std::move(draw)), device_(device), enabled_(enabled) {
  if (enabled_) worker_ = std::thread([this] { work(); });
}

BatchPrefetcher::~BatchPrefetcher() {
  if (!worker_.joinable()) return;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    stopping_ = true;
  }
  changed_.notify_all();
  worker_.join();  // after the batch in flight, if any: no step takes it
}

BatchPrefetcher::Built BatchPrefetcher::build(std::mt19937_64 rng) const {
  torch::NoGradGuard no_grad;  // grad mode is per thread: a new thread starts with it on
  auto refs = draw_(rng);
  return {data::make_batch(dataset_, refs, device_), rng};
}

void BatchPrefetcher::work() {
  std::unique_lock<std::mutex> lock(mutex_);
  for (;;) {
    changed_.wait(lock, [this] { return stopping_ || job_.has_value(); });
    if (stopping_) return;
    const std::mt19937_64 rng = *job_;
    job_.reset();
    lock.unlock();
    std::optional<Built> built;
    std::exception_ptr error;
    try {
      built = build(rng);
    } catch (...) {
      error = std::current_exception();
    }
    lock.lock();
    ready_ = std::move(built);
    error_ = error;
    changed_.notify_all();
  }
}

void BatchPrefetcher::start(const std::mt19937_64& rng) {
  if (!enabled_) return;
  std::unique_lock<std::mutex> lock(mutex_);
  // One batch at a time: wait for the one in flight (begun, or posted and not yet begun).
  changed_.wait(lock, [this] { return !from_ || ready_ || error_; });
  ready_.reset();
  error_ = nullptr;
  from_ = rng;
  job_ = rng;
  changed_.notify_all();
}

std::function<void(int64_t, const std::mt19937_64&)> BatchPrefetcher::ahead_hook() {
  if (!enabled_) return {};
  return [this](int64_t, const std::mt19937_64& rng) { start(rng); };
}

data::Batch BatchPrefetcher::take(std::mt19937_64& rng) {
  if (enabled_) {
    std::unique_lock<std::mutex> lock(mutex_);
    if (from_ && *from_ == rng) {
      changed_.wait(lock, [this] { return ready_.has_value() || error_ != nullptr; });
      from_.reset();
      if (error_) {
        auto error = error_;
        error_ = nullptr;
        std::rethrow_exception(error);
      }
      Built built = std::move(*ready_);
      ready_.reset();
      rng = built.rng;
      ++prefetched_;
      return std::move(built.batch);
    }
  }
  Built built = build(rng);
  rng = built.rng;
  return std::move(built.batch);
}

}  // namespace funphase::train
