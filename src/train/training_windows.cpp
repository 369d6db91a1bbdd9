// What a training step draws: windows shared out over the sources, then
// played at a random speed and mirrored where those augmentations are on
// (train/trainer.h). Shared by the autoencoder and DeepPhase trainers.
#include <algorithm>
#include <cmath>
#include <random>
#include <set>
#include <string>
#include <vector>

#include "funphase/core/error.h"
#include "funphase/core/text.h"
#include "funphase/data/sources.h"
#include "funphase/train/trainer.h"

namespace funphase::train {

TrainingWindows::TrainingWindows(const data::MotionDataset& dataset, const std::vector<data::WindowRef>& train_refs,
                                 const std::map<std::string, double>& weights) {
  std::vector<std::string> names;
  auto refs = data::windows_by_source(dataset, train_refs, &names);
  for (size_t g = 0; g < refs.size(); ++g) {  // sources without train windows are left out
    if (refs[g].empty()) continue;
    names_.push_back(names[g]);
    refs_.push_back(std::move(refs[g]));
  }
  if (names_.empty()) throw Error("no training windows to draw from");
  double total = 0;
  for (const auto& name : names_) {
    auto w = weights.find(name);
    const double weight = w == weights.end() ? 1.0 : w->second;
    if (!std::isfinite(weight) || weight <= 0) throw Error("source '" + name + "': weight must be finite and > 0");
    shares_.push_back(weight);
    total += weight;
  }
  double sum = 0;
  for (auto& s : shares_) {
    s /= total;
    sum += s;
    cumulative_.push_back(sum);
  }
}

data::WindowRef TrainingWindows::draw(std::mt19937_64& rng) const {
  size_t source = 0;
  if (refs_.size() > 1) {
    const double u = std::uniform_real_distribution<double>(0.0, 1.0)(rng);
    while (source + 1 < cumulative_.size() && u >= cumulative_[source]) ++source;
  }
  const auto& refs = refs_[source];
  return refs[std::uniform_int_distribution<size_t>(0, refs.size() - 1)(rng)];
}

std::vector<data::WindowRef> draw_training_windows(const data::MotionDataset& dataset,
                                                   const std::vector<data::WindowRef>& train_refs,
                                                   const TrainOptions& opt, std::mt19937_64& rng) {
  return draw_training_windows(dataset, TrainingWindows(dataset, train_refs), opt, rng);
}

std::vector<data::WindowRef> draw_training_windows(const data::MotionDataset& dataset, const TrainingWindows& windows,
                                                   const TrainOptions& opt, std::mt19937_64& rng) {
  std::vector<data::WindowRef> refs;
  for (int64_t b = 0; b < opt.batch_size; ++b) refs.push_back(windows.draw(rng));
  if (opt.speed_augment > 0) {
    std::uniform_real_distribution<double> speed(1.0 - opt.speed_augment, 1.0 + opt.speed_augment);
    const int64_t frames = dataset.options().window_frames;
    for (auto& ref : refs) ref = data::at_speed(ref, speed(rng), dataset.clips()[ref.clip].num_frames(), frames);
  }
  if (opt.mirror_augment > 0) {
    std::bernoulli_distribution mirror(opt.mirror_augment);
    for (auto& ref : refs) ref.mirrored = mirror(rng);
  }
  return refs;
}

BatchPrefetcher training_batches(const data::MotionDataset& dataset, const TrainingWindows& windows,
                                 const TrainOptions& opt, torch::Device device) {
  return BatchPrefetcher(
      dataset, [&dataset, &windows, &opt](std::mt19937_64& rng) { return draw_training_windows(dataset, windows, opt, rng); },
      device, opt.prefetch);
}

std::string check_mirroring(const TrainOptions& opt, const data::MotionDataset& dataset) {
  if (opt.mirror_augment <= 0) return "";
  std::string line = format_text("mirror images of %.0f%% of the training windows", 100 * opt.mirror_augment);
  const auto& skeletons = dataset.skeletons();
  std::set<int64_t> drawn;  // skeletons with train windows: a held-out-only one is never mirrored
  for (const auto& ref : dataset.windows(data::Split::Train)) drawn.insert(dataset.skeleton_index_of(ref.clip));
  for (size_t s = 0; s < skeletons.size(); ++s) {
    if (!drawn.count(static_cast<int64_t>(s))) continue;
    const auto& map = dataset.mirror_map(static_cast<int64_t>(s));  // every actor's bones are checked
    bool seen = false;  // a topology's actors share one map: one report each
    for (size_t e = 0; e < s; ++e) seen = seen || skeletons[e].same_topology(skeletons[s]);
    if (seen) continue;
    int64_t pairs = 0;
    double lowest = 3;
    for (size_t j = 0; j < map.partner.size(); ++j) {
      pairs += map.partner[j] > static_cast<int64_t>(j);
      lowest = std::min(lowest, map.agreement[j]);
    }
    const double degrees = std::acos(std::clamp((lowest - 1) / 2, -1.0, 1.0)) * 180 / std::acos(-1.0);
    line += format_text("; '%s': %lld joint pairs, mean poses mirrored within %.1f degrees",
                        skeletons[s].name.c_str(), static_cast<long long>(pairs), degrees);
  }
  return line;
}

}  // namespace funphase::train
