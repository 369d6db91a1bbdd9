#include "funphase/eval/generation_eval.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <map>
#include <set>
#include <sstream>

#include <nlohmann/json.hpp>
#include <torch/torch.h>

#include "funphase/core/error.h"
#include "funphase/diffusion/config.h"
#include "funphase/eval/metrics.h"

namespace funphase::eval {
namespace {

// The physical metrics of Table 2, by eval/metrics.h name.
const char* const kPhysical[] = {"foot_sliding", "coherence", "acl"};

struct PhysicalAccumulators {
  std::vector<std::unique_ptr<Metric>> metrics;
  std::vector<std::unique_ptr<MetricAccumulator>> acc;
  PhysicalAccumulators() {
    for (const char* name : kPhysical) {
      metrics.push_back(make_metric(name));
      acc.push_back(metrics.back()->start());
    }
  }
  void add(const Motion& motion) {
    for (auto& a : acc) a->add(motion, nullptr);
  }
  void into(GenerationRow& row) const {
    row.foot_sliding = acc[0]->value();
    row.coherence = acc[1]->value();
    row.accl = acc[2]->value();
  }
};

// Rows [k] drawn without replacement from [n] (all when k >= n), seeded.
torch::Tensor draw(int64_t n, int64_t k, uint64_t seed) {
  auto gen = at::detail::createCPUGenerator(seed);
  torch::Tensor perm = torch::randperm(n, gen, torch::kInt64);
  return std::get<0>(perm.slice(0, 0, std::min(n, k)).sort());
}

uint64_t mix_seed(uint64_t seed, int64_t repeat, int64_t style) {
  return seed * 1000003ULL + static_cast<uint64_t>(repeat) * 7919ULL + static_cast<uint64_t>(style);
}

std::string row_label(const diffusion::DiffusionRun& run) {
  return run.ae.config.model.use_phase ? "FunPhase" : "Function Diff.";
}

std::string fmt(double v, int digits) {
  if (!std::isfinite(v)) return "n/a";
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*f", digits, v);
  return buf;
}

std::string fmt(const MeanStd& m, int digits) {
  if (!std::isfinite(m.mean)) return "n/a";
  return fmt(m.mean, digits) + " ± " + fmt(m.std, digits);
}

nlohmann::json mean_std_json(const MeanStd& m) {
  return {{"mean", m.mean}, {"std", m.std}, {"repeats", m.count}};
}

}  // namespace

void validate_generation_eval_options(const GenerationEvalOptions& o) {
  auto bad = [](const std::string& what) { throw Error("eval-gen: " + what); };
  if (o.count < 2) bad("--count must be at least 2 (diversity needs pairs), got " + std::to_string(o.count));
  if (o.repeats < 1) bad("--repeats must be at least 1, got " + std::to_string(o.repeats));
  if (o.steps.empty()) bad("--steps needs at least one DDIM step count");
  for (auto s : o.steps) {
    if (s < 1) bad("--steps: step counts must be at least 1, got " + std::to_string(s));
  }
  if (!(o.eta >= 0 && std::isfinite(o.eta))) bad("--eta must be >= 0");
  if (!std::isfinite(o.guidance)) bad("--guidance must be finite");
}

bool differ_only_in_phase_transform(const diffusion::DiffusionRun& a, const diffusion::DiffusionRun& b) {
  if (a.phase_transform() == b.phase_transform()) return false;
  if (a.config.ae_run != b.config.ae_run || a.config.data_path != b.config.data_path ||
      a.config.classes != b.config.classes || a.config.label_pattern != b.config.label_pattern)
    return false;
  nlohmann::json ja = a.config.diffusion, jb = b.config.diffusion;
  ja["train"].erase("phase_transform");
  jb["train"].erase("phase_transform");
  return ja == jb;
}

GenerationResults evaluate_generation(const TrainedStyleClassifier& classifier, const std::vector<data::Clip>& clips,
                                      std::vector<diffusion::DiffusionRun*> runs, const GenerationEvalOptions& o,
                                      const GenerationProgress& progress) {
  validate_generation_eval_options(o);
  if (runs.empty()) throw Error("eval-gen: no diffusion run given");
  GenerationResults results;
  results.classifier_dir = classifier.dir.string();
  results.classifier_heldout_accuracy = classifier.heldout_accuracy;
  results.main_steps = *std::max_element(o.steps.begin(), o.steps.end());
  const int64_t T = classifier.config.window_frames;
  const double fps = classifier.options.fps;

  // Styles every run and the classifier know, in the classifier's order.
  for (const auto& style : classifier.classes) {
    bool everywhere = true;
    for (auto* run : runs) {
      const auto& s = run->styles();
      everywhere &= std::find(s.begin(), s.end(), style) != s.end();
    }
    if (everywhere) results.styles.push_back(style);
  }
  if (results.styles.empty()) {
    throw Error("eval-gen: the runs and the classifier " + classifier.dir.string() +
                " share no style (the classifier knows " + std::to_string(classifier.classes.size()) +
                "; are they trained on the same data?)");
  }
  const int64_t S = static_cast<int64_t>(results.styles.size());

  // Real motion: reference windows (classifier training clips) and held-out
  // windows per style.
  const auto roles = style_clip_roles(clips, classifier.options);
  std::vector<torch::Tensor> reference_parts;
  std::vector<std::vector<torch::Tensor>> held(S);
  std::vector<const data::Clip*> held_clips;
  for (size_t c = 0; c < clips.size(); ++c) {
    if (roles[c] < 0) continue;
    torch::Tensor w = clip_style_windows(classifier, clips[c]);
    if (roles[c] == 0) {
      if (w.size(0) > 0) reference_parts.push_back(w);
      continue;
    }
    auto it = std::find(results.styles.begin(), results.styles.end(), clips[c].labels.at(classifier.options.label_kind));
    if (it == results.styles.end()) continue;
    held_clips.push_back(&clips[c]);
    if (w.size(0) > 0) held[it - results.styles.begin()].push_back(w);
  }
  if (reference_parts.empty()) throw Error("eval-gen: no window of the classifier's training clips in the data");
  torch::Tensor reference = style_features(classifier, torch::cat(reference_parts, 0));
  results.reference_windows = reference.size(0);

  const int64_t total_work = (1 + static_cast<int64_t>(runs.size() * o.steps.size())) * o.repeats * S;
  int64_t done = 0;

  // --- Real motion row.
  {
    GenerationRow& row = results.real;
    row.label = "Real motion";
    std::vector<double> fids, fids_pf, divs;
    int64_t right = 0, seen = 0;
    std::vector<torch::Tensor> held_all(S);
    for (int64_t s = 0; s < S; ++s) {
      if (held[s].empty()) {
        // The split is by clip, not stratified: a style may have no held-out clip.
        results.real_missing_styles.push_back(results.styles[s]);
        continue;
      }
      held_all[s] = torch::cat(held[s], 0);
      torch::Tensor logits = style_logits(classifier, held_all[s]);
      const int64_t cls = classifier.class_index(results.styles[s]);
      right += logits.argmax(1).eq(cls).sum().item<int64_t>();
      seen += logits.size(0);
    }
    if (seen == 0) {
      throw Error("eval-gen: no held-out window of the classifier " + classifier.dir.string() +
                  " in the data (its held-out clips are all shorter than " + std::to_string(T) + " frames)");
    }
    for (int64_t r = 0; r < o.repeats; ++r) {
      std::vector<torch::Tensor> feats, per_style;
      for (int64_t s = 0; s < S; ++s) {
        if (!held_all[s].defined()) {
          if (progress) progress("real motion", ++done, total_work);
          continue;
        }
        torch::Tensor pick = held_all[s].index_select(0, draw(held_all[s].size(0), o.count, mix_seed(o.seed, r, s)));
        per_style.push_back(pick);
        feats.push_back(style_features(classifier, pick));
        if (progress) progress("real motion", ++done, total_work);
      }
      auto f = fid(torch::cat(feats, 0), reference);
      fids.push_back(f.fid);
      fids_pf.push_back(f.fid_per_feature);
      divs.push_back(diversity(per_style));
      row.motions = f.count;
    }
    row.fid = mean_std(fids);
    row.fid_per_feature = mean_std(fids_pf);
    row.diversity = mean_std(divs);
    row.accuracy = static_cast<double>(right) / static_cast<double>(seen);
    PhysicalAccumulators phys;
    const auto feet = select_feet(held_clips.front()->skeleton, o.foot_patterns);
    for (const auto* clip : held_clips) phys.add(make_motion(*clip, feet));
    phys.into(row);
  }

  // --- One row per run and step count.
  for (auto* run : runs) {
    const auto& train_skeleton = run->ae.skeletons.front().skeleton;
    if (train_skeleton.names != classifier.joint_names || train_skeleton.parents != classifier.parents) {
      throw Error("eval-gen: " + run->dir.string() + " generates a skeleton of " +
                  std::to_string(train_skeleton.num_joints()) + " joints, not the one the classifier " +
                  classifier.dir.string() + " reads");
    }
    for (int64_t steps : o.steps) {
      GenerationRow row;
      row.label = row_label(*run);
      row.variant = run->variant();
      row.run = run->dir.string();
      row.phase_transform = run->phase_transform();
      row.steps = steps;
      std::vector<double> fids, fids_pf, divs;
      int64_t right = 0, seen = 0;
      double sampling_seconds = 0.0;
      PhysicalAccumulators phys;
      std::vector<int64_t> feet;
      for (int64_t r = 0; r < o.repeats; ++r) {
        std::vector<torch::Tensor> feats, per_style;
        for (int64_t s = 0; s < S; ++s) {
          diffusion::GenerateRequest request;
          request.style = results.styles[s];
          request.count = o.count;
          request.seconds = static_cast<double>(T + 1) / fps;  // at least one classifier window
          request.fps = fps;
          request.sampling.steps = steps;
          request.sampling.eta = o.eta;
          request.sampling.guidance = o.guidance;
          request.sampling.seed = mix_seed(o.seed, r, s);
          const auto t0 = std::chrono::steady_clock::now();
          auto motions = diffusion::generate(*run, request);
          sampling_seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
          std::vector<torch::Tensor> windows;
          for (const auto& m : motions) {
            torch::Tensor w = clip_style_windows(classifier, m.clip);
            if (w.size(0) == 0) {
              throw Error("eval-gen: " + run->dir.string() + " generated " + std::to_string(m.clip.num_frames()) +
                          " frames, fewer than the classifier's window of " + std::to_string(T));
            }
            windows.push_back(w.slice(0, 0, 1));
            if (feet.empty()) feet = select_feet(m.clip.skeleton, o.foot_patterns);
            phys.add(make_motion(m.clip, feet));
          }
          torch::Tensor x = torch::cat(windows, 0);
          per_style.push_back(x);
          feats.push_back(style_features(classifier, x));
          StyleClassifier model = classifier.model;  // a shared handle: the module is not const
          torch::NoGradGuard no_grad;
          torch::Tensor logits = model->classify_features(feats.back().to(classifier.device)).to(torch::kCPU);
          right += logits.argmax(1).eq(classifier.class_index(results.styles[s])).sum().item<int64_t>();
          seen += logits.size(0);
          if (progress) progress(row.run + " @" + std::to_string(steps) + " steps", ++done, total_work);
        }
        auto f = fid(torch::cat(feats, 0), reference);
        fids.push_back(f.fid);
        fids_pf.push_back(f.fid_per_feature);
        divs.push_back(diversity(per_style));
        row.motions = f.count;
      }
      row.fid = mean_std(fids);
      row.fid_per_feature = mean_std(fids_pf);
      row.diversity = mean_std(divs);
      row.accuracy = static_cast<double>(right) / static_cast<double>(seen);
      row.seconds_per_motion = sampling_seconds / static_cast<double>(seen);
      phys.into(row);
      results.rows.push_back(std::move(row));
    }
  }

  // Table 6 pairs at the main step count.
  for (size_t i = 0; i < runs.size(); ++i) {
    for (size_t j = 0; j < runs.size(); ++j) {
      if (runs[i]->phase_transform() || !differ_only_in_phase_transform(*runs[i], *runs[j])) continue;
      auto row_of = [&](size_t k) {
        for (size_t q = 0; q < results.rows.size(); ++q) {
          if (results.rows[q].run == runs[k]->dir.string() && results.rows[q].steps == results.main_steps)
            return static_cast<int64_t>(q);
        }
        return int64_t{-1};
      };
      results.phase_ablation.emplace_back(row_of(i), row_of(j));
    }
  }
  return results;
}

std::string generation_markdown(const GenerationResults& r, const std::string& preamble) {
  std::ostringstream md;
  md << "# Generation results\n\n" << preamble << "\n\n";
  md << "## Table 2 layout (DDIM " << r.main_steps << " steps)\n\n";
  md << "| Method | Run | FID ↓ | Accuracy (%) ↑ | Diversity ↑ | Foot Sliding ↓ | Coherence ↑ | ACCL ↓ |\n";
  md << "|---|---|---|---|---|---|---|---|\n";
  auto line = [&](const GenerationRow& row) {
    md << "| " << row.label << " | " << (row.run.empty() ? "-" : "`" + row.run + "`") << " | " << fmt(row.fid, 2)
       << " | " << fmt(100.0 * row.accuracy, 2) << " | " << fmt(row.diversity, 2) << " | "
       << fmt(row.foot_sliding, 2) << " | " << fmt(row.coherence, 2) << " | " << fmt(row.accl, 2) << " |\n";
  };
  for (const auto& row : r.rows) {
    if (row.steps == r.main_steps) line(row);
  }
  line(r.real);
  const int64_t generated = r.rows.empty() ? 0 : r.rows.front().motions;
  md << "\nFID of each repeat's set (" << generated << " generated motions; real motion: " << r.real.motions
     << " held-out windows) against " << r.reference_windows
     << " windows of the classifier's training clips, mean ± std over repeats (FID / feature size, CAMDM's "
        "variant, is in results.json); diversity in cm; foot sliding and coherence are ratios to the mean root step; ACCL in "
        "m/s². Styles: ";
  for (size_t i = 0; i < r.styles.size(); ++i) md << (i ? ", " : "") << r.styles[i];
  if (!r.real_missing_styles.empty()) {
    md << ". Real motion has no held-out window of ";
    for (size_t i = 0; i < r.real_missing_styles.size(); ++i) md << (i ? ", " : "") << r.real_missing_styles[i];
    md << " (the classifier's split is by clip), so its row covers the other styles";
  }
  md << ". Classifier " << r.classifier_dir << ": held-out accuracy " << fmt(100.0 * r.classifier_heldout_accuracy, 1)
     << " %.\n";
  if (!r.phase_ablation.empty()) {
    md << "\n## Table 6 layout (phase transform ablation, DDIM " << r.main_steps << " steps)\n\n";
    md << "| Phase Transf. | Run | FID ↓ | Accuracy (%) ↑ | Diversity ↑ |\n|---|---|---|---|---|\n";
    for (const auto& [without, with] : r.phase_ablation) {
      for (auto idx : {without, with}) {
        if (idx < 0) continue;
        const auto& row = r.rows[idx];
        md << "| " << (row.phase_transform ? "Yes" : "No") << " | `" << row.run << "` | " << fmt(row.fid, 2) << " | "
           << fmt(100.0 * row.accuracy, 2) << " | " << fmt(row.diversity, 2) << " |\n";
      }
    }
  }
  md << "\n## DDIM steps: sampling time and quality\n\n";
  md << "| Run | Steps | Seconds per motion | FID ↓ | Accuracy (%) ↑ |\n|---|---|---|---|---|\n";
  for (const auto& row : r.rows) {
    md << "| `" << row.run << "` | " << row.steps << " | " << fmt(row.seconds_per_motion, 3) << " | "
       << fmt(row.fid, 2) << " | " << fmt(100.0 * row.accuracy, 2) << " |\n";
  }
  return md.str();
}

nlohmann::json generation_json(const GenerationResults& r) {
  auto row_json = [](const GenerationRow& row) {
    return nlohmann::json{{"label", row.label},
                          {"variant", row.variant},
                          {"run", row.run},
                          {"phase_transform", row.phase_transform},
                          {"steps", row.steps},
                          {"fid", mean_std_json(row.fid)},
                          {"fid_per_feature", mean_std_json(row.fid_per_feature)},
                          {"accuracy", row.accuracy},
                          {"diversity_cm", mean_std_json(row.diversity)},
                          {"foot_sliding", row.foot_sliding},
                          {"coherence", row.coherence},
                          {"accl_m_s2", row.accl},
                          {"seconds_per_motion", row.seconds_per_motion},
                          {"motions_per_repeat", row.motions}};
  };
  nlohmann::json rows = nlohmann::json::array();
  for (const auto& row : r.rows) rows.push_back(row_json(row));
  nlohmann::json ablation = nlohmann::json::array();
  for (const auto& [without, with] : r.phase_ablation) {
    ablation.push_back({{"without", without >= 0 ? r.rows[without].run : ""},
                        {"with", with >= 0 ? r.rows[with].run : ""}});
  }
  return {{"rows", rows},
          {"real_motion", row_json(r.real)},
          {"styles", r.styles},
          {"real_missing_styles", r.real_missing_styles},
          {"reference_windows", r.reference_windows},
          {"main_steps", r.main_steps},
          {"phase_ablation", ablation},
          {"classifier", r.classifier_dir},
          {"classifier_heldout_accuracy", r.classifier_heldout_accuracy}};
}

}  // namespace funphase::eval
