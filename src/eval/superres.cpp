// The super-resolution table of `funphase eval` (docs/evaluation.md).
#include <algorithm>
#include <cmath>
#include <limits>

#include <torch/torch.h>

#include "table_helpers.h"

namespace funphase::eval {
using detail::first_frames;
using detail::fps_text;
using detail::kNaN;
using detail::row_label;

namespace {

// Frames `index` ([n] int64, n >= 1) of a motion.
Motion frames_of(const Motion& m, const torch::Tensor& index) {
  Motion out = m;
  out.positions = m.positions.index_select(0, index);
  if (m.local_rotations.defined()) out.local_rotations = m.local_rotations.index_select(0, index);
  return out;
}

// The clips among `selected` sampled at an integer multiple (2 or more) of
// `rate`, with that multiple; their names, rates and multiples go into `s`.
std::vector<std::pair<const data::Clip*, int64_t>> high_rate_clips(const std::vector<data::Clip>& clips,
                                                                    const std::vector<int64_t>& selected, double rate,
                                                                    SuperResResults& s) {
  std::vector<std::pair<const data::Clip*, int64_t>> high;
  for (int64_t i : selected) {
    const auto& c = clips[static_cast<size_t>(i)];
    const auto m = static_cast<int64_t>(std::llround(c.fps / rate));
    if (m < 2 || std::abs(c.fps - static_cast<double>(m) * rate) > 1e-6 * c.fps) continue;
    high.emplace_back(&c, m);
    s.clips.push_back(c.name);
    if (std::none_of(s.clip_fps.begin(), s.clip_fps.end(), [&](double f) { return std::abs(f - c.fps) < 1e-6; }))
      s.clip_fps.push_back(c.fps);
    if (std::find(s.multiples.begin(), s.multiples.end(), m) == s.multiples.end()) s.multiples.push_back(m);
  }
  std::sort(s.clip_fps.begin(), s.clip_fps.end());
  std::sort(s.multiples.begin(), s.multiples.end());
  return high;
}

// The truth at a clip's own rate on its first `frames` frames, and which of
// those lie on the runs' grid (every `multiple`-th) and which between.
struct GridSplit {
  Motion truth;
  torch::Tensor seen, unseen;  // [n] int64 frame indices
};

GridSplit split_on_grid(const data::Clip& clip, int64_t frames, int64_t multiple,
                        const std::vector<std::string>& patterns) {
  GridSplit g;
  g.truth = make_motion(first_frames(clip, frames), select_feet(clip.skeleton, patterns));
  const auto index = torch::arange(frames, torch::kInt64);
  const auto on_grid = index.remainder(multiple) == 0;
  g.seen = index.masked_select(on_grid);
  g.unseen = index.masked_select(on_grid.logical_not());
  return g;
}

// One method's row: position error on the grid frames and between them, ACL.
SuperResRow score_method(const Metric& position, const Metric& acl, const std::vector<data::Clip>& recon,
                         const std::vector<GridSplit>& grid, const std::vector<int64_t>& frames,
                         double ground_truth_acl) {
  auto seen_acc = position.start();
  auto unseen_acc = position.start();
  auto acl_acc = acl.start();
  for (size_t i = 0; i < grid.size(); ++i) {
    const Motion& truth = grid[i].truth;
    const Motion pred = make_motion(first_frames(recon[i], frames[i]), truth.feet, truth.ground_cm);
    if (grid[i].seen.numel() > 0) {
      const Motion p = frames_of(pred, grid[i].seen), t = frames_of(truth, grid[i].seen);
      seen_acc->add(p, &t);
    }
    if (grid[i].unseen.numel() > 0) {
      const Motion p = frames_of(pred, grid[i].unseen), t = frames_of(truth, grid[i].unseen);
      unseen_acc->add(p, &t);
    }
    acl_acc->add(pred, nullptr);
  }
  SuperResRow row;
  row.seen_position_cm = seen_acc->value();
  row.unseen_position_cm = unseen_acc->value();
  // NaN when the seen error is 0 (a ratio to nothing) or either is undefined.
  row.unseen_over_seen = row.seen_position_cm > 0 ? row.unseen_position_cm / row.seen_position_cm : kNaN;
  row.acl = acl_acc->value();
  row.acl_over_truth = ground_truth_acl > 0 ? row.acl / ground_truth_acl : kNaN;
  return row;
}

}  // namespace

SuperResResults detail::superres_table(const std::vector<Method*>& methods, const std::vector<data::Clip>& clips,
                               const std::vector<int64_t>& selected, double rate,
                               const std::vector<std::string>& patterns, const MetricOptions& metric_options,
                               const ProgressFn& progress) {
  SuperResResults s;
  s.fps = rate;
  if (!(rate > 0)) {
    s.note = "No super-resolution table: the runs work at each clip's own frame rate, so no clip is sampled above it";
    return s;
  }
  const auto high = high_rate_clips(clips, selected, rate, s);
  if (high.empty()) {
    s.note = "No super-resolution table: no evaluated clip's frame rate is an integer multiple (2 or more) of the runs' " +
             fps_text(rate);
    return s;
  }
  const size_t n = high.size();
  const auto total = static_cast<int64_t>(n);
  std::vector<int64_t> frames(n);
  for (size_t i = 0; i < n; ++i) frames[i] = high[i].first->num_frames();
  std::vector<std::vector<data::Clip>> recon(methods.size());
  for (size_t m = 0; m < methods.size(); ++m) {
    const std::string what = methods[m]->label() + " super-resolution";
    for (size_t i = 0; i < n; ++i) {
      if (progress) progress(what, static_cast<int64_t>(i), total);
      recon[m].push_back(methods[m]->reconstruct(*high[i].first));
      frames[i] = std::min(frames[i], recon[m].back().num_frames());
    }
    if (progress) progress(what, total, total);
  }
  // The truth on the frames every method returned.
  std::vector<GridSplit> grid;
  std::vector<Motion> truth;
  for (size_t i = 0; i < n; ++i) {
    grid.push_back(split_on_grid(*high[i].first, frames[i], high[i].second, patterns));
    truth.push_back(grid.back().truth);
    s.frames += frames[i];
    s.seen_frames += grid.back().seen.numel();
    s.unseen_frames += grid.back().unseen.numel();
  }
  const auto position = make_metric("position_cm", metric_options);
  const auto acl = make_metric("acl", metric_options);
  s.ground_truth_acl = evaluate(*acl, truth);
  for (size_t m = 0; m < methods.size(); ++m) {
    SuperResRow row = score_method(*position, *acl, recon[m], grid, frames, s.ground_truth_acl);
    row.label = row_label(methods, m);
    row.run = methods[m]->run_dir().string();
    row.code_numbers = methods[m]->code_numbers();
    row.resampled = !methods[m]->decodes_any_rate();
    s.rows.push_back(std::move(row));
  }
  return s;
}

}  // namespace funphase::eval
