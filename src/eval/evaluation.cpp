// Table 1 and Table 7 of the paper for any set of runs on the same clips:
// the scoring (evaluation_report.cpp writes the results as Markdown and JSON).
#include "funphase/eval/evaluation.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <sstream>

#include <nlohmann/json.hpp>
#include <torch/torch.h>

#include "funphase/core/error.h"
#include "funphase/data/cache.h"
#include "funphase/data/resample.h"
#include "funphase/train/clip_codec.h"
#include "funphase/train/inbetween_eval.h"
#include "funphase/train/run.h"
#include "table_helpers.h"

namespace funphase::eval {
using detail::first_frames;
using detail::format_value;
using detail::fps_text;
using detail::kNaN;
using detail::row_label;

std::string detail::format_value(double v, int decimals) {
  if (!std::isfinite(v)) return "n/a";
  char buf[64];
  std::snprintf(buf, sizeof(buf), "%.*f", decimals, v);
  return buf;
}

namespace {

int decimals_for(const std::string& metric) { return metric == "position_cm" ? 2 : 3; }

// The first `frames` frames of a clip.
}  // namespace

data::Clip detail::first_frames(const data::Clip& clip, int64_t frames) {
  if (clip.num_frames() == frames) return clip;
  data::Clip c = clip;
  c.rotations = clip.rotations.slice(0, 0, frames).contiguous();
  c.root_positions = clip.root_positions.slice(0, 0, frames).contiguous();
  return c;
}

// The row label of methods[m]: its label(), with the run folder's name added
// when another method of the table has the same label (two FunPhase-32C runs).
std::string detail::row_label(const std::vector<Method*>& methods, size_t m) {
  const std::string label = methods[m]->label();
  for (size_t k = 0; k < methods.size(); ++k) {
    if (k == m || methods[k]->label() != label || methods[m]->run_dir().empty()) continue;
    // The folder's name, or its whole path where two runs share the name.
    const auto name = methods[m]->run_dir().filename();
    bool same_name = false;
    for (size_t o = 0; o < methods.size(); ++o) {
      same_name = same_name || (o != m && methods[o]->label() == label && methods[o]->run_dir().filename() == name);
    }
    return label + " (" + (same_name ? methods[m]->run_dir().string() : name.string()) + ")";
  }
  return label;
}
namespace {


// A method in a message: its run folder, or its label for a PCA row.
std::string who(const Method* m) { return m->run_dir().empty() ? m->label() : m->run_dir().string(); }

// "30", "29.97".
std::string rate_number(double fps) {
  const bool whole = std::abs(fps - std::round(fps)) < 1e-6;
  return format_value(fps, whole ? 0 : 2);
}

// "30 fps", "29.97 fps"; "each clip's own rate" for 0.
}  // namespace

std::string detail::fps_text(double fps) { return fps > 0 ? rate_number(fps) + " fps" : std::string("each clip's own rate"); }

// "60 fps" / "60, 120 fps".
std::string detail::rates_text(const std::vector<double>& rates) {
  std::string out;
  for (double r : rates) out += (out.empty() ? "" : ", ") + rate_number(r);
  return out + " fps";
}

namespace {

// At most `max_clips` of `all`, spread evenly (max_clips <= 0: all of them).
std::vector<int64_t> spread_evenly(const std::vector<int64_t>& all, int64_t max_clips) {
  const auto n = static_cast<int64_t>(all.size());
  if (max_clips <= 0 || max_clips >= n) return all;
  std::vector<int64_t> picked;
  for (int64_t i = 0; i < max_clips; ++i) picked.push_back(all[static_cast<size_t>(i * n / max_clips)]);
  return picked;
}

}  // namespace

const std::vector<std::string>& table1_columns() {
  static const std::vector<std::string> columns{"position_cm", "rotation_rad", "npss",
                                                "foot_sliding", "penetration_cm", "acl"};
  return columns;
}

const std::vector<std::string>& per_clip_columns() {
  static const std::vector<std::string> columns{"position_cm", "rotation_rad"};
  return columns;
}

data::DatasetOptions runs_cut(const std::vector<Method*>& methods) {
  if (methods.empty()) throw Error("no runs to evaluate");
  const auto& first = methods.front()->dataset_options();
  for (auto* m : methods) {
    const auto& o = m->dataset_options();
    const bool same = o.split_in_time == first.split_in_time &&
                      (!o.split_in_time || (o.val_fraction == first.val_fraction && o.test_fraction == first.test_fraction));
    if (!same)
      throw Error(methods.front()->run_dir().string() + " and " + m->run_dir().string() +
                  " split the clips differently (one in time, or other val / test shares): they have no test frames in common");
  }
  return first;
}

double runs_fps(const std::vector<Method*>& methods) {
  if (methods.empty()) throw Error("no runs to evaluate");
  const Method* fixed = nullptr;
  for (auto* m : methods) {
    const double fps = m->model_fps();
    if (!(fps > 0)) continue;  // works at each clip's own rate
    if (!fixed) {
      fixed = m;
    } else if (std::abs(fps - fixed->model_fps()) > 1e-6) {
      throw Error(who(fixed) + " works at " + fps_text(fixed->model_fps()) + " and " + who(m) + " at " +
                  fps_text(fps) + ": Table 1 scores every run at its own rate, so the runs of one evaluation must "
                  "share one; evaluate them separately");
    }
  }
  return fixed ? fixed->model_fps() : 0.0;
}

std::vector<int64_t> every_clip(const std::vector<data::Clip>& clips, int64_t max_clips) {
  if (clips.empty()) throw Error("no clips to evaluate");
  std::vector<int64_t> all;
  for (size_t i = 0; i < clips.size(); ++i) all.push_back(static_cast<int64_t>(i));
  return spread_evenly(all, max_clips);
}

std::vector<int64_t> common_clips(const std::vector<Method*>& methods, const std::vector<data::Clip>& clips,
                                  data::Split split, int64_t max_clips) {
  if (methods.empty()) throw Error("no runs to evaluate");
  std::vector<bool> keep(clips.size(), true);
  for (auto* m : methods) {
    auto splits = m->split_of(clips);
    for (size_t i = 0; i < clips.size(); ++i) keep[i] = keep[i] && splits[i] == split;
  }
  std::vector<int64_t> all;
  for (size_t i = 0; i < clips.size(); ++i) {
    if (keep[i]) all.push_back(static_cast<int64_t>(i));
  }
  if (all.empty()) {
    std::string runs;
    for (auto* m : methods) runs += (runs.empty() ? "" : ", ") + m->run_dir().string();
    throw Error(std::string("no clip of the data is in the ") + data::split_name(split) + " split of every run (" +
                runs + "); runs trained with different split seeds or data hold out different clips");
  }
  return spread_evenly(all, max_clips);
}

namespace {

// A run that works at each clip's own rate can share a table with runs at
// `rate` only when every selected clip is at that rate.
void require_one_rate(const std::vector<Method*>& methods, const std::vector<data::Clip>& clips,
                      const std::vector<int64_t>& selected, double rate) {
  if (!(rate > 0)) return;
  for (auto* m : methods) {
    if (m->model_fps() > 0) continue;
    for (int64_t i : selected) {
      const auto& c = clips[static_cast<size_t>(i)];
      if (std::abs(c.fps - rate) > 1e-6)
        throw Error(who(m) + " works at each clip's own frame rate and the other runs at " + fps_text(rate) +
                    ", but clip '" + c.name + "' is at " + fps_text(c.fps) +
                    ": Table 1 needs one rate for every run; evaluate them separately");
    }
  }
}

// Every method's reconstruction of every reference; `frames` ([refs] on
// entry, each reference's length) is cut to the shortest reconstruction.
std::vector<std::vector<data::Clip>> reconstruct_all(const std::vector<Method*>& methods,
                                                     const std::vector<data::Clip>& refs, const ProgressFn& progress,
                                                     std::vector<int64_t>& frames) {
  const auto total = static_cast<int64_t>(refs.size());
  std::vector<std::vector<data::Clip>> recon(methods.size());
  for (size_t m = 0; m < methods.size(); ++m) {
    const std::string what = methods[m]->label() + " reconstruct";
    for (size_t i = 0; i < refs.size(); ++i) {
      if (progress) progress(what, static_cast<int64_t>(i), total);
      recon[m].push_back(methods[m]->reconstruct(refs[i]));
      frames[i] = std::min(frames[i], recon[m].back().num_frames());
    }
    if (progress) progress(what, total, total);
  }
  return recon;
}

// Every metric over all clips into row.values, and per_clip_columns() on
// each clip alone into row.per_clip.
void score_row(const std::vector<std::unique_ptr<Metric>>& metrics, const std::vector<Motion>& pred,
               const std::vector<Motion>& refs, MetricRow& row) {
  const auto& per_clip = per_clip_columns();
  for (const auto& metric : metrics) {
    const std::string& name = metric->info().name;
    row.values[name] = evaluate(*metric, pred, refs);
    if (std::find(per_clip.begin(), per_clip.end(), name) == per_clip.end()) continue;
    for (size_t i = 0; i < refs.size(); ++i) row.per_clip[name].push_back(evaluate(*metric, {pred[i]}, {refs[i]}));
  }
}

}  // namespace

EvalResults evaluate(const std::vector<Method*>& methods, const std::vector<data::Clip>& clips,
                     const std::vector<int64_t>& selected, const EvalOptions& options, const ProgressFn& progress) {
  torch::NoGradGuard no_grad;
  if (selected.empty()) throw Error("no clips to evaluate");
  EvalResults out;
  auto metrics = reconstruction_metrics(options.metrics);
  for (const auto& m : metrics) out.metrics.push_back(m->info());

  // Feet: one set of name patterns for the whole dataset.
  const auto& first = clips[static_cast<size_t>(selected.front())];
  const auto patterns = options.foot_patterns.empty() ? auto_foot_patterns(first) : options.foot_patterns;
  for (int64_t f : select_feet(first.skeleton, patterns)) out.feet.push_back(first.skeleton.names[static_cast<size_t>(f)]);

  // One rate for every method: Table 1 is scored where the models work.
  const double rate = runs_fps(methods);
  out.fps = rate;
  require_one_rate(methods, clips, selected, rate);

  // References, once: the clips resampled to the methods' rate (as loaded
  // when they work at each clip's own).
  std::vector<data::Clip> refs;
  std::vector<std::vector<int64_t>> feet;
  for (int64_t i : selected) {
    const auto& c = clips[static_cast<size_t>(i)];
    refs.push_back(rate > 0 && std::abs(c.fps - rate) > 1e-9 ? data::resample(c, rate) : c);
    feet.push_back(select_feet(c.skeleton, patterns));
    out.clips.push_back(c.name);
  }

  // Ground truth's physical metrics, on the frames every method gives back
  // (the references are cut to the shortest reconstruction below, so these
  // are computed after the methods ran).
  std::vector<int64_t> frames(refs.size());
  for (size_t i = 0; i < refs.size(); ++i) frames[i] = refs[i].num_frames();

  const auto recon = reconstruct_all(methods, refs, progress, frames);

  std::vector<Motion> ref_motions;
  for (size_t i = 0; i < refs.size(); ++i) {
    ref_motions.push_back(make_motion(first_frames(refs[i], frames[i]), feet[i]));
    out.clip_frames.push_back(frames[i]);
    out.frames += frames[i];
    out.seconds_of_motion += frames[i] / refs[i].fps;
  }
  out.ground_truth.label = "Ground truth";
  for (const auto& metric : metrics) {
    if (metric->info().needs_reference) continue;
    out.ground_truth.values[metric->info().name] = evaluate(*metric, ref_motions);
  }
  for (size_t m = 0; m < methods.size(); ++m) {
    std::vector<Motion> pred;
    for (size_t i = 0; i < refs.size(); ++i) {
      // The scene's ground is the reference's: penetration is measured against it.
      pred.push_back(make_motion(first_frames(recon[m][i], frames[i]), feet[i], ref_motions[i].ground_cm));
    }
    MetricRow row;
    row.label = row_label(methods, m);
    row.run = methods[m]->run_dir().string();
    row.code_numbers = methods[m]->code_numbers();
    score_row(metrics, pred, ref_motions, row);
    out.reconstruction.push_back(std::move(row));
  }

  // Super-resolution: the clips as loaded, where their rate is a multiple of the runs'.
  if (options.superres) {
    out.superres = detail::superres_table(methods, clips, selected, rate, patterns, options.metrics, progress);
  } else {
    out.superres.fps = rate;
    out.superres.note = "Super-resolution table: not computed (--no-superres)";
  }

  if (options.inbetween) detail::inbetween_table(methods, refs, options, progress, out);
  return out;
}

}  // namespace funphase::eval
