// The batch built ahead of its step on a second thread: the same windows,
// tensors and generator state as the step building it itself, handed over
// only for the generator it was started from, errors carried across.
#include "funphase/train/batch_prefetch.h"

#include <gtest/gtest.h>
#include <torch/torch.h>

#include <atomic>
#include <future>
#include <stdexcept>

#include "funphase/core/error.h"
#include "funphase/train/trainer.h"
#include "support/test_support.h"
#include "train_fixtures.h"

using namespace funphase;
using namespace funphase::train;
using namespace funphase::train::testing;

namespace {

TrainOptions augmented_options() {
  TrainOptions opt;
  opt.batch_size = 6;
  opt.speed_augment = 0.2;  // both augmentations: every draw the step makes
  opt.mirror_augment = 0.5;
  return opt;
}

void expect_same_batch(const data::Batch& a, const data::Batch& b) {
  ASSERT_EQ(a.refs.size(), b.refs.size());
  for (size_t i = 0; i < a.refs.size(); ++i) EXPECT_TRUE(a.refs[i] == b.refs[i]) << "window " << i;
  EXPECT_TRUE(torch::equal(a.rot6d, b.rot6d));
  EXPECT_TRUE(torch::equal(a.root_normalized, b.root_normalized));
  EXPECT_TRUE(torch::equal(a.positions, b.positions));
}

}  // namespace

// The trainers' batches (training_batches) of the synthetic gaits.
class TrainingBatches : public ::testing::Test {
 protected:
  BatchPrefetcher batches(bool prefetch) {
    (prefetch ? ahead_ : inline_).prefetch = prefetch;
    return training_batches(dataset_, windows_, prefetch ? ahead_ : inline_, torch::kCPU);
  }
  const data::MotionDataset dataset_ = small_dataset();
  const TrainingWindows windows_{dataset_, dataset_.windows(data::Split::Train)};
  TrainOptions inline_ = augmented_options(), ahead_ = augmented_options();
};

TEST_F(TrainingBatches, APrefetchedBatchIsTheOneTheStepWouldHaveBuilt) {
  auto inline_batches = batches(false);
  auto prefetched_batches = batches(true);
  for (uint64_t step = 0; step < 3; ++step) {
    std::mt19937_64 built_here(100 + step), built_ahead(100 + step);
    prefetched_batches.start(built_ahead);
    const auto expected = inline_batches.take(built_here);
    const auto got = prefetched_batches.take(built_ahead);
    expect_same_batch(expected, got);
    EXPECT_TRUE(built_here == built_ahead) << "the generator left where drawing leaves it";
  }
  EXPECT_EQ(prefetched_batches.prefetched(), 3);
  EXPECT_EQ(inline_batches.prefetched(), 0);
  EXPECT_FALSE(inline_batches.ahead_hook());  // disabled: no driver hook to call
  EXPECT_TRUE(prefetched_batches.ahead_hook());
  inline_batches.start(std::mt19937_64(7));  // disabled: start does nothing
  std::mt19937_64 rng(7);
  inline_batches.take(rng);
  EXPECT_EQ(inline_batches.prefetched(), 0);
}

TEST_F(TrainingBatches, ABatchStartedFromAnotherGeneratorIsNotHandedOver) {
  auto ahead = batches(true);
  ahead.start(std::mt19937_64(1));
  std::mt19937_64 other(2), expected_rng(2);
  const auto got = ahead.take(other);  // not step 1's generator: built now, from `other`
  EXPECT_EQ(ahead.prefetched(), 0);
  const auto expected =
      data::make_batch(dataset_, draw_training_windows(dataset_, windows_, ahead_, expected_rng), torch::kCPU);
  expect_same_batch(expected, got);
  EXPECT_TRUE(other == expected_rng);
  std::mt19937_64 first(1);
  ahead.take(first);  // the one in flight is still there for its own generator
  EXPECT_EQ(ahead.prefetched(), 1);
}

TEST(BatchPrefetch, AStepWithAnotherGeneratorBuildsItsOwnWhileOneIsInFlight) {
  // The draw from generator 1 is held on the building thread until released,
  // so the other step's take() certainly runs while that batch is in flight.
  const auto dataset = small_dataset();
  const std::mt19937_64 held(1);
  std::promise<void> release;
  std::shared_future<void> released = release.get_future().share();
  std::atomic<int> held_draws{0};
  BatchPrefetcher batches(
      dataset,
      [&](std::mt19937_64& rng) -> std::vector<data::WindowRef> {
        if (rng == held) {
          ++held_draws;
          released.wait();
        }
        data::WindowRef ref;
        ref.clip = static_cast<int64_t>(rng() % dataset.clips().size());
        return {ref};
      },
      torch::kCPU, true);
  batches.start(held);
  std::mt19937_64 other(2);
  const auto own = batches.take(other);  // would wait for ever if it waited for the held batch
  EXPECT_EQ(batches.prefetched(), 0);
  std::mt19937_64 expected(2);
  EXPECT_EQ(own.refs.at(0).clip, static_cast<int64_t>(expected() % dataset.clips().size()));
  release.set_value();
  std::mt19937_64 first(1);
  const auto taken = batches.take(first);
  EXPECT_EQ(batches.prefetched(), 1);
  EXPECT_EQ(held_draws.load(), 1);  // drawn once, on the building thread
  std::mt19937_64 again(1);
  EXPECT_EQ(taken.refs.at(0).clip, static_cast<int64_t>(again() % dataset.clips().size()));
  EXPECT_TRUE(first == again);
}

TEST(BatchPrefetch, AnErrorOnTheBuildingThreadReachesTheStepThatTakesIt) {
  const auto dataset = small_dataset();
  std::atomic<int> draws{0};
  BatchPrefetcher batches(
      dataset,
      [&](std::mt19937_64& rng) -> std::vector<data::WindowRef> {
        ++draws;
        data::WindowRef ref;
        ref.clip = static_cast<int64_t>(dataset.clips().size()) + static_cast<int64_t>(rng() % 2);  // no such clip
        return {ref};
      },
      torch::kCPU, true);
  batches.start(std::mt19937_64(3));
  std::mt19937_64 rng(3);
  const auto message = funphase::testing::error_message([&] { batches.take(rng); });
  EXPECT_NE(message.find("is not in the dataset"), std::string::npos) << message;
  EXPECT_EQ(draws.load(), 1);  // thrown once, on the building thread, rethrown here
  batches.start(std::mt19937_64(4));  // the destructor waits for (and drops) one no step takes
}

namespace {

// --prefetch auto's rule: a core of its own for the building thread, or a GPU.
TEST(PrefetchPays, WhereTheBuildingThreadHasACoreOrAGpuComputes) {
  EXPECT_TRUE(prefetch_pays(2, 1, 1, false));   // one run at --threads 1 on 2 CPUs
  EXPECT_FALSE(prefetch_pays(2, 1, 2, false));  // --nproc 2 at 1 thread each
  EXPECT_FALSE(prefetch_pays(1, 1, 1, false));  // pinned to one CPU (taskset -c 0)
  EXPECT_FALSE(prefetch_pays(2, 2, 1, false));  // --threads 2 takes both
  EXPECT_TRUE(prefetch_pays(16, 4, 3, false));  // 12 threads on 16 CPUs
  EXPECT_FALSE(prefetch_pays(12, 4, 3, false));
  EXPECT_TRUE(prefetch_pays(1, 1, 1, true));    // a GPU computes the steps
  EXPECT_FALSE(prefetch_pays(0, 0, 0, false));  // counts under 1 count as 1
  EXPECT_TRUE(prefetch_pays(2, 0, 0, false));
}

}  // namespace
