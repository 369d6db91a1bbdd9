// Table 1 and Table 7 of the paper for any set of runs on the same clips.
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
namespace {


// "60 fps" / "60, 120 fps".
std::string rates_text(const std::vector<double>& rates) {
  std::string out;
  for (double r : rates) out += (out.empty() ? "" : ", ") + rate_number(r);
  return out + " fps";
}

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
    for (const auto& metric : metrics) row.values[metric->info().name] = evaluate(*metric, pred, ref_motions);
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

namespace {

const MetricInfo& metric_info(const EvalResults& r, const std::string& name) {
  for (const auto& i : r.metrics)
    if (i.name == name) return i;
  throw Error("unknown metric " + name);
}

// One Table-1-style table: a row per method, then the ground truth's
// values (— where a metric needs a reference).
void metric_table(std::ostringstream& md, const EvalResults& r, const std::vector<std::string>& columns) {
  auto arrow = [](const MetricInfo& i) { return i.direction == Direction::LowerIsBetter ? " ↓" : " ↑"; };
  md << "| Method |";
  for (const auto& c : columns) md << " " << metric_info(r, c).title << arrow(metric_info(r, c)) << " |";
  md << "\n|---|";
  for (size_t i = 0; i < columns.size(); ++i) md << "---:|";
  md << "\n";
  for (const auto& row : r.reconstruction) {
    md << "| " << row.label << " |";
    for (const auto& c : columns) md << " " << format_value(row.values.at(c), decimals_for(c)) << " |";
    md << "\n";
  }
  md << "| " << r.ground_truth.label << " |";
  for (const auto& c : columns) {
    auto it = r.ground_truth.values.find(c);
    md << " " << (it == r.ground_truth.values.end() ? "—" : format_value(it->second, decimals_for(c))) << " |";
  }
  md << "\n";
}

void reconstruction_section(std::ostringstream& md, const EvalResults& r) {
  md << "## Reconstruction (Table 1)\n\n";
  md << r.clips.size() << " whole clips, " << r.frames << " frames (" << format_value(r.seconds_of_motion, 1)
     << " s of motion), "
     << (r.fps > 0 ? "resampled to the runs' " + fps_text(r.fps) + ", where every method reconstructs and is scored"
                   : std::string("each at its own frame rate (the runs work at each clip's own)"))
     << "; feet:";
  for (const auto& f : r.feet) md << " " << f;
  md << ". Ground truth: the physical metrics of the reference clips themselves.\n\n";
  metric_table(md, r, table1_columns());
  std::string sizes;
  for (const auto& row : r.reconstruction) {
    if (row.code_numbers > 0) sizes += (sizes.empty() ? "" : ", ") + row.label + " " + std::to_string(row.code_numbers);
  }
  if (!sizes.empty()) md << "\nNumbers per window in each code: " << sizes << ".\n";
  std::vector<std::string> rest;
  for (const auto& i : r.metrics) {
    if (std::find(table1_columns().begin(), table1_columns().end(), i.name) == table1_columns().end()) rest.push_back(i.name);
  }
  if (!rest.empty()) {
    md << "\nFurther physical metrics on the same reconstructions:\n\n";
    metric_table(md, r, rest);
  }
}

void superres_section(std::ostringstream& md, const EvalResults& r) {
  const auto& sr = r.superres;
  if (!sr.rows.empty()) {
    const std::string high = rates_text(sr.clip_fps);
    std::string times;
    for (auto m : sr.multiples) times += (times.empty() ? "" : ", ") + std::to_string(m) + "×";
    md << "\n## Super-resolution\n\n"
       << sr.clips.size() << " clips at " << high << " (" << times << " the runs' " << fps_text(sr.fps) << "), "
       << sr.frames << " frames, each reconstructed whole at its own rate. Seen: the " << sr.seen_frames
       << " frames on the runs' " << fps_text(sr.fps)
       << " grid (index % m = 0), the frames the encoder reads and the training clips hold; unseen: the "
       << sr.unseen_frames << " frames between them, which no training clip holds. ACL at the clips' rate. Rows \"decoded\" query their decoder at the clips' rate; "
          "rows \"resampled\" reconstruct at "
       << fps_text(sr.fps)
       << " and are resampled (rotations by SLERP, the root linearly), a baseline of their own. Unseen ÷ seen is n/a "
          "where the seen error is 0.\n\n"
       << "| Method | Frames | Seen (cm) ↓ | Unseen (cm) ↓ | Unseen ÷ seen | ACL (m/s^2) | ACL ÷ truth |\n"
       << "|---|---|---:|---:|---:|---:|---:|\n";
    const std::string decoded = sr.clip_fps.size() == 1 ? "decoded at " + high : std::string("decoded at the clip's rate");
    for (const auto& row : sr.rows) {
      md << "| " << row.label << " | " << (row.resampled ? "resampled from " + fps_text(sr.fps) : decoded) << " | "
         << format_value(row.seen_position_cm, 2) << " | " << format_value(row.unseen_position_cm, 2) << " | "
         << format_value(row.unseen_over_seen, 3) << " | " << format_value(row.acl, 3) << " | "
         << format_value(row.acl_over_truth, 3) << " |\n";
    }
    md << "| Ground truth | " << high << " | — | — | — | " << format_value(sr.ground_truth_acl, 3) << " | "
       << format_value(sr.ground_truth_acl > 0 ? 1.0 : kNaN, 3) << " |\n";
  }
  if (!sr.note.empty()) md << "\n" << sr.note << ".\n";
}

void inbetween_section(std::ostringstream& md, const EvalResults& r) {
  if (!r.inbetween.empty()) {
    md << "\n## Keyframe in-betweening (Table 7)\n\nMean joint position error (cm) by keyframe distance; windows of "
          "the runs' frame rate, keyframes every K frames plus each window's last frame.\n\n| KF Dist. |";
    for (auto d : r.keyframe_distances) md << " " << d << " |";
    md << "\n|---|";
    for (size_t i = 0; i < r.keyframe_distances.size(); ++i) md << "---:|";
    md << "\n";
    for (const auto& row : r.inbetween) {
      md << "| " << row.label << " |";
      for (double v : row.position_cm) md << " " << format_value(v, 2) << " |";
      md << "\n";
    }
    md << "\n" << r.inbetween.front().windows << " windows.\n";
  }
  if (!r.inbetween_note.empty()) md << "\n" << r.inbetween_note << ".\n";
}

}  // namespace

std::string results_markdown(const EvalResults& r, const std::string& preamble) {
  std::ostringstream md;
  md << preamble;
  reconstruction_section(md, r);
  superres_section(md, r);
  inbetween_section(md, r);
  return md.str();
}

nlohmann::json results_json(const EvalResults& r) {
  using nlohmann::json;
  auto number = [](double v) { return std::isfinite(v) ? json(v) : json(nullptr); };
  json metrics = json::array();
  for (const auto& i : r.metrics) {
    metrics.push_back({{"name", i.name},
                       {"title", i.title},
                       {"units", i.units},
                       {"direction", i.direction == Direction::LowerIsBetter ? "lower_is_better" : "higher_is_better"},
                       {"needs_reference", i.needs_reference}});
  }
  auto row_json = [&](const MetricRow& row) {
    json values = json::object();
    for (const auto& [k, v] : row.values) values[k] = number(v);
    json j{{"label", row.label}, {"values", values}};
    if (!row.run.empty()) j["run"] = row.run;
    if (row.code_numbers > 0) j["code_numbers"] = row.code_numbers;
    return j;
  };
  json recon = json::array();
  for (const auto& row : r.reconstruction) recon.push_back(row_json(row));
  json inbetween = json::array();
  for (const auto& row : r.inbetween) {
    json pos = json::array(), rot = json::array();
    for (double v : row.position_cm) pos.push_back(number(v));
    for (double v : row.rotation_rad) rot.push_back(number(v));
    json j{{"label", row.label}, {"position_cm", pos}, {"rotation_rad", rot}, {"windows", row.windows}};
    if (!row.run.empty()) j["run"] = row.run;
    inbetween.push_back(j);
  }
  const auto& sr = r.superres;
  json superres_rows = json::array();
  for (const auto& row : sr.rows) {
    json j{{"label", row.label},
           {"resampled", row.resampled},
           {"seen_position_cm", number(row.seen_position_cm)},
           {"unseen_position_cm", number(row.unseen_position_cm)},
           {"unseen_over_seen", number(row.unseen_over_seen)},
           {"acl", number(row.acl)},
           {"acl_over_truth", number(row.acl_over_truth)}};
    if (!row.run.empty()) j["run"] = row.run;
    if (row.code_numbers > 0) j["code_numbers"] = row.code_numbers;
    superres_rows.push_back(j);
  }
  json superres{{"fps", sr.fps > 0 ? json(sr.fps) : json(nullptr)},
                {"clip_fps", sr.clip_fps},
                {"multiples", sr.multiples},
                {"clips", sr.clips},
                {"frames", sr.frames},
                {"seen_frames", sr.seen_frames},
                {"unseen_frames", sr.unseen_frames},
                {"ground_truth", {{"label", "Ground truth"}, {"acl", number(sr.ground_truth_acl)}}},
                {"rows", superres_rows},
                {"note", sr.note}};
  return {{"metrics", metrics},
          {"reconstruction_fps", r.fps > 0 ? json(r.fps) : json(nullptr)},
          {"reconstruction", recon},
          {"ground_truth", row_json(r.ground_truth)},
          {"clips", r.clips},
          {"frames", r.frames},
          {"seconds_of_motion", r.seconds_of_motion},
          {"feet", r.feet},
          {"inbetween", {{"keyframe_distances", r.keyframe_distances}, {"rows", inbetween}, {"note", r.inbetween_note}}},
          {"superres", superres}};
}

}  // namespace funphase::eval
