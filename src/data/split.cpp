#include <cmath>
#include <numeric>
#include <random>

#include "funphase/data/dataset.h"

namespace funphase::data {
namespace {

// Fisher-Yates with raw mt19937_64 draws: std::shuffle and the standard
// distributions differ between standard libraries, this does not.
void seeded_shuffle(std::vector<int64_t>& items, uint64_t seed) {
  std::mt19937_64 rng(seed);
  for (int64_t i = static_cast<int64_t>(items.size()) - 1; i > 0; --i) {
    int64_t j = static_cast<int64_t>(rng() % static_cast<uint64_t>(i + 1));
    std::swap(items[i], items[j]);
  }
}

int64_t share(double fraction, int64_t n) { return static_cast<int64_t>(std::llround(fraction * n)); }

}  // namespace

std::vector<Split> split_clips(const std::vector<Clip>& clips, const DatasetOptions& options) {
  validate_dataset_options(options);
  const int64_t n = static_cast<int64_t>(clips.size());
  std::vector<Split> splits(n, Split::Train);
  bool predefined = false;
  for (const auto& c : clips) predefined |= !c.predefined_split.empty();

  std::vector<int64_t> pool;
  int64_t test_count = 0;
  if (predefined) {
    for (int64_t i = 0; i < n; ++i) {
      if (clips[i].predefined_split == "test") splits[i] = Split::Test;
      else pool.push_back(i);
    }
  } else {
    pool.resize(n);
    std::iota(pool.begin(), pool.end(), 0);
    test_count = share(options.test_fraction, n);
  }
  seeded_shuffle(pool, options.seed);
  const int64_t total = static_cast<int64_t>(pool.size());
  int64_t val_count = share(options.val_fraction, predefined ? total : n);
  // Keep one clip for training whenever there is one to keep.
  while (total > 0 && test_count + val_count > total - 1) {
    if (val_count >= test_count && val_count > 0) --val_count;
    else --test_count;
  }
  for (int64_t k = 0; k < total; ++k) {
    if (k < test_count) splits[pool[k]] = Split::Test;
    else if (k < test_count + val_count) splits[pool[k]] = Split::Val;
  }
  return splits;
}

}  // namespace funphase::data
