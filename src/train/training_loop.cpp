#include "funphase/train/training_loop.h"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <string>

#include <nlohmann/json.hpp>
#include <torch/torch.h>

#include "funphase/core/atomic_file.h"
#include "funphase/core/error.h"

namespace funphase::train {
namespace fs = std::filesystem;

const std::vector<data::WindowRef>& training_windows(const data::MotionDataset& dataset) {
  const auto& refs = dataset.windows(data::Split::Train);
  if (refs.empty()) {
    throw Error("no training windows: every train clip is shorter than " +
                std::to_string(dataset.options().window_frames) + " frames");
  }
  return refs;
}
using nlohmann::json;

std::mt19937_64 step_rng(uint64_t seed, int64_t step) {
  std::seed_seq seq{static_cast<uint32_t>(seed), static_cast<uint32_t>(seed >> 32), static_cast<uint32_t>(step),
                    static_cast<uint32_t>(static_cast<uint64_t>(step) >> 32), 0x5eedu};
  return std::mt19937_64(seq);
}

torch::Tensor sample_sorted(std::mt19937_64& rng, int64_t n, int64_t count) {
  std::vector<int64_t> all(static_cast<size_t>(n));
  for (int64_t i = 0; i < n; ++i) all[static_cast<size_t>(i)] = i;
  for (int64_t i = 0; i < count; ++i) {  // partial Fisher-Yates
    std::uniform_int_distribution<int64_t> pick(i, n - 1);
    std::swap(all[static_cast<size_t>(i)], all[static_cast<size_t>(pick(rng))]);
  }
  all.resize(static_cast<size_t>(count));
  std::sort(all.begin(), all.end());
  return torch::tensor(all, torch::kInt64);
}

torch::Tensor sample_input_frames(std::mt19937_64& rng, int64_t frames, double min_fraction) {
  if (min_fraction >= 1.0) return torch::arange(frames, torch::kInt64);
  std::uniform_real_distribution<double> share(std::max(0.0, min_fraction), 1.0);
  const int64_t kept = std::clamp<int64_t>(std::llround(share(rng) * static_cast<double>(frames)),
                                           std::min<int64_t>(2, frames), frames);
  return sample_sorted(rng, frames, kept);
}

std::vector<data::WindowRef> spread(const std::vector<data::WindowRef>& refs, int64_t count) {
  if (static_cast<int64_t>(refs.size()) <= count) return refs;
  std::vector<data::WindowRef> out;
  for (int64_t i = 0; i < count; ++i) out.push_back(refs[static_cast<size_t>(i * static_cast<int64_t>(refs.size()) / count)]);
  return out;
}

void truncate_log(const fs::path& log, int64_t steps_done) {
  if (!fs::exists(log)) return;
  std::istringstream in(read_file(log));
  std::string kept, line;
  while (std::getline(in, line)) {
    if (line.empty()) continue;
    try {
      if (json::parse(line).value("step", int64_t{0}) <= steps_done) kept += line + "\n";
    } catch (const json::exception&) {
      // A line cut by a kill mid-write: drop it.
    }
  }
  write_text_atomically(log, kept);
}

}  // namespace funphase::train
