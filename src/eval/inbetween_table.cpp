// Table 7 of `funphase eval`: keyframe in-betweening of every FunPhase and
// Function AE run on the evaluated clips, beside SLERP (train/inbetween_eval.h).
#include <algorithm>
#include <cmath>

#include <torch/torch.h>

#include "funphase/train/clip_codec.h"
#include "funphase/train/inbetween_eval.h"
#include "table_helpers.h"

namespace funphase::eval {

namespace {

bool same_values(const std::vector<double>& a, const std::vector<double>& b) {
  if (a.size() != b.size()) return false;
  for (size_t i = 0; i < a.size(); ++i) {
    if (std::abs(a[i] - b[i]) > 1e-9 * std::max(1.0, std::abs(a[i]))) return false;
  }
  return true;
}

}  // namespace

void detail::inbetween_table(const std::vector<Method*>& methods, const std::vector<data::Clip>& refs,
                             const EvalOptions& options, const ProgressFn& progress, EvalResults& out) {
  // Table 7 on the same clips: mark them all "test" so evaluate_inbetween's
  // split (the run's seed on this clip list) keeps exactly them.
  std::vector<data::Clip> marked = refs;
  for (auto& c : marked) c.predefined_split = "test";
  out.keyframe_distances = options.keyframe_distances;
  std::vector<InbetweenRowOut> slerps, function_ae, funphase;
  for (size_t index = 0; index < methods.size(); ++index) {
    auto* method = methods[index];
    auto* trained = method->funphase_model();
    if (!trained) continue;
    // Clips shorter than a window at the run's rate give no window; with
    // none at all the table is left out (and says why) rather than failing
    // the reconstruction table with it.
    bool any_window = false;
    for (const auto& c : marked) {
      const double fps = train::model_fps(*trained, c);
      const auto frames_at_rate = static_cast<int64_t>(std::floor((c.num_frames() - 1) * fps / c.fps + 1e-9)) + 1;
      any_window = any_window || frames_at_rate >= options.inbetween_window;
    }
    if (!any_window) {
      out.inbetween_note = "no clip has " + std::to_string(options.inbetween_window) + " frames at the rate of " +
                           method->run_dir().string() + "; no in-betweening table";
      continue;
    }
    // One distance at a time, so long evaluations show progress.
    const auto steps = static_cast<int64_t>(options.keyframe_distances.size());
    const std::string what = method->label() + " in-betweening";
    std::vector<train::InbetweenRow> rows;
    for (int64_t k = 0; k < steps; ++k) {
      if (progress) progress(what, k, steps);
      auto one = train::evaluate_inbetween(*trained, marked, data::Split::Test,
                                           {options.keyframe_distances[static_cast<size_t>(k)]},
                                           options.inbetween_window, options.inbetween_max_windows,
                                           /*clips_carry_split=*/true);
      rows.push_back(one.front());
    }
    if (progress) progress(what, steps, steps);
    InbetweenRowOut model, enforced, slerp;
    model.label = detail::row_label(methods, index);
    model.run = enforced.run = method->run_dir().string();
    enforced.label = model.label + ", keyframes enforced";
    slerp.label = "SLERP";
    for (const auto& r : rows) {
      model.position_cm.push_back(r.model_position_cm);
      model.rotation_rad.push_back(r.model_rotation_rad);
      enforced.position_cm.push_back(r.enforced_position_cm);
      enforced.rotation_rad.push_back(r.enforced_rotation_rad);
      enforced.windows = r.windows;
      slerp.position_cm.push_back(r.slerp_position_cm);
      slerp.rotation_rad.push_back(r.slerp_rotation_rad);
      model.windows = slerp.windows = r.windows;
    }
    bool known = false;
    for (const auto& s : slerps) known = known || same_values(s.position_cm, slerp.position_cm);
    if (!known) {
      // Runs at different frame rates cut different windows: one SLERP row per rate.
      if (!slerps.empty()) slerp.label = "SLERP (" + detail::format_value(train::model_fps(*trained, refs.front()), 0) + " fps)";
      slerps.push_back(slerp);
    }
    auto& group = trained->config.model.use_phase ? funphase : function_ae;
    group.push_back(std::move(model));
    group.push_back(std::move(enforced));
  }
  for (auto* group : {&slerps, &function_ae, &funphase}) {
    for (auto& r : *group) out.inbetween.push_back(std::move(r));
  }
}

}  // namespace funphase::eval
