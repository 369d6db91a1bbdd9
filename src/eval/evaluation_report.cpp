// The results of `funphase eval` as Markdown and JSON (evaluation.h).
#include <cmath>
#include <sstream>

#include <nlohmann/json.hpp>

#include "funphase/core/error.h"
#include "funphase/eval/evaluation.h"
#include "table_helpers.h"

namespace funphase::eval {
using detail::format_value;
using detail::fps_text;
using detail::kNaN;
using detail::rates_text;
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

// Table 1's position error clip by clip, at the end: the table's mean can
// hide one clip that carries a difference between runs.
void per_clip_section(std::ostringstream& md, const EvalResults& r) {
  if (r.reconstruction.empty() || r.clip_frames.size() != r.clips.size()) return;
  md << "\n## Per clip\n\n" << metric_info(r, "position_cm").title
     << " on each clip alone, reconstructed as in Table 1, whose value is their mean weighted by frames × joints "
        "(by frames where every clip has the same skeleton).\n\n| Clip | Frames |";
  for (const auto& row : r.reconstruction) md << " " << row.label << " |";
  md << "\n|---|---:|";
  for (size_t m = 0; m < r.reconstruction.size(); ++m) md << "---:|";
  md << "\n";
  for (size_t i = 0; i < r.clips.size(); ++i) {
    md << "| " << r.clips[i] << " | " << r.clip_frames[i] << " |";
    for (const auto& row : r.reconstruction) {
      auto it = row.per_clip.find("position_cm");
      md << " " << format_value(it == row.per_clip.end() ? kNaN : it->second.at(i), 2) << " |";
    }
    md << "\n";
  }
}

}  // namespace

std::string results_markdown(const EvalResults& r, const std::string& preamble) {
  std::ostringstream md;
  md << preamble;
  reconstruction_section(md, r);
  superres_section(md, r);
  inbetween_section(md, r);
  per_clip_section(md, r);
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
    if (!row.per_clip.empty()) {
      json per_clip = json::object();
      for (const auto& [k, values] : row.per_clip) {
        for (double v : values) per_clip[k].push_back(number(v));
      }
      j["per_clip"] = per_clip;
    }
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
          {"clip_frames", r.clip_frames},
          {"frames", r.frames},
          {"seconds_of_motion", r.seconds_of_motion},
          {"feet", r.feet},
          {"inbetween", {{"keyframe_distances", r.keyframe_distances}, {"rows", inbetween}, {"note", r.inbetween_note}}},
          {"superres", superres}};
}

}  // namespace funphase::eval
