#include <cmath>
#include <numeric>
#include <random>

#include "funphase/data/dataset.h"
#include "funphase/data/sources.h"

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

// The split of one source's clips (`clips`, in dataset order).
std::vector<Split> split_group(const std::vector<const Clip*>& clips, const DatasetOptions& options) {
  const int64_t n = static_cast<int64_t>(clips.size());
  std::vector<Split> splits(n, Split::Train);
  bool predefined = false;
  for (const auto* c : clips) predefined |= !c->predefined_split.empty();

  std::vector<int64_t> pool;
  int64_t test_count = 0;
  bool predefined_val = false;
  if (predefined) {
    for (int64_t i = 0; i < n; ++i) {
      if (clips[i]->predefined_split == "test") splits[i] = Split::Test;
      else if (clips[i]->predefined_split == "val") splits[i] = Split::Val, predefined_val = true;
      else pool.push_back(i);
    }
  } else {
    pool.resize(n);
    std::iota(pool.begin(), pool.end(), 0);
    test_count = share(options.test_fraction, n);
  }
  seeded_shuffle(pool, options.seed);
  const int64_t total = static_cast<int64_t>(pool.size());
  int64_t val_count = predefined_val ? 0 : share(options.val_fraction, predefined ? total : n);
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

}  // namespace

std::vector<Split> split_clips(const std::vector<Clip>& clips, const DatasetOptions& options) {
  validate_dataset_options(options);
  // Each source (skeleton name) is split on its own, in first-seen order, so
  // that a source's held-out clips are the same whatever it is trained beside.
  std::vector<Split> splits(clips.size(), Split::Train);
  for (const auto& group : clips_by_source(clips)) {
    std::vector<const Clip*> part;
    for (int64_t i : group) part.push_back(&clips[static_cast<size_t>(i)]);
    const auto got = split_group(part, options);
    for (size_t k = 0; k < group.size(); ++k) splits[static_cast<size_t>(group[k])] = got[k];
  }
  return splits;
}

std::vector<Clip> split_clips_in_time(std::vector<Clip> clips, const DatasetOptions& options) {
  if (!options.split_in_time) return clips;
  validate_dataset_options(options);
  std::vector<Clip> parts;
  for (auto& clip : clips) {
    const int64_t n = clip.num_frames();
    const int64_t test = share(options.test_fraction, n), val = share(options.val_fraction, n);
    const int64_t bounds[4] = {0, n - val - test, n - test, n};
    const char* names[3] = {"train", "val", "test"};
    for (int k = 0; k < 3; ++k) {
      const int64_t first = bounds[k], count = bounds[k + 1] - bounds[k];
      if (count <= 0) continue;
      Clip part = clip;
      part.name = clip.name + "#" + names[k];
      part.predefined_split = names[k];
      part.rotations = clip.rotations.narrow(0, first, count).contiguous();
      part.root_positions = clip.root_positions.narrow(0, first, count).contiguous();
      parts.push_back(std::move(part));
    }
  }
  return parts;
}

}  // namespace funphase::data
