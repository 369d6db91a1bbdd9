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
  if (a.config.ae_run != b.config.ae_run || a.config.classes != b.config.classes ||
      data::sources_to_json(a.config.sources) != data::sources_to_json(b.config.sources))
    return false;
  nlohmann::json ja = a.config.diffusion, jb = b.config.diffusion;
  ja["train"].erase("phase_transform");
  jb["train"].erase("phase_transform");
  return ja == jb;
}

namespace {

// Styles every run and the classifier know, in the classifier's order.
std::vector<std::string> shared_styles(const TrainedStyleClassifier& classifier,
                                       const std::vector<diffusion::DiffusionRun*>& runs) {
  std::vector<std::string> styles;
  for (const auto& style : classifier.classes) {
    bool everywhere = true;
    for (auto* run : runs) {
      const auto& s = run->styles();
      everywhere &= std::find(s.begin(), s.end(), style) != s.end();
    }
    if (everywhere) styles.push_back(style);
  }
  if (styles.empty()) {
    throw Error("eval-gen: the runs and the classifier " + classifier.dir.string() +
                " share no style (the classifier knows " + std::to_string(classifier.classes.size()) +
                "; are they trained on the same data?)");
  }
  return styles;
}

// Real motion: the reference set (features of the classifier's training
// clips' windows) and the held-out clips' windows per style.
struct RealWindows {
  torch::Tensor reference;                       // [R, features]
  std::vector<std::vector<torch::Tensor>> held;  // [style] window batches
  std::vector<const data::Clip*> held_clips;     // every held-out clip of a shared style
};

RealWindows real_windows(const TrainedStyleClassifier& classifier, const std::vector<data::Clip>& clips,
                         const std::vector<std::string>& styles) {
  RealWindows real;
  real.held.resize(styles.size());
  const auto roles = style_clip_roles(clips, classifier.options);
  std::vector<torch::Tensor> reference_parts;
  for (size_t c = 0; c < clips.size(); ++c) {
    if (roles[c] < 0) continue;
    torch::Tensor w = clip_style_windows(classifier, clips[c]);
    if (roles[c] == 0) {
      if (w.size(0) > 0) reference_parts.push_back(w);
      continue;
    }
    auto it = std::find(styles.begin(), styles.end(), clips[c].labels.at(classifier.options.label_kind));
    if (it == styles.end()) continue;
    real.held_clips.push_back(&clips[c]);
    if (w.size(0) > 0) real.held[it - styles.begin()].push_back(w);
  }
  if (reference_parts.empty()) throw Error("eval-gen: no window of the classifier's training clips in the data");
  real.reference = style_features(classifier, torch::cat(reference_parts, 0));
  return real;
}

// The progress of the whole evaluation: one unit per style, repeat and row.
struct WorkCounter {
  const GenerationProgress& report;
  int64_t total = 0, done = 0;
  void step(const std::string& what) {
    ++done;
    if (report) report(what, done, total);
  }
};

// One row's scores over its repeats: FID and diversity per repeated set,
// accuracy over every classified window.
struct RepeatedScores {
  std::vector<double> fids, fids_per_feature, diversities;
  int64_t right = 0, seen = 0, motions = 0;
  void add_set(const std::vector<torch::Tensor>& features, const std::vector<torch::Tensor>& per_style,
               const torch::Tensor& reference) {
    auto f = fid(torch::cat(features, 0), reference);
    fids.push_back(f.fid);
    fids_per_feature.push_back(f.fid_per_feature);
    diversities.push_back(diversity(per_style));
    motions = f.count;
  }
  void into(GenerationRow& row) const {
    row.fid = mean_std(fids);
    row.fid_per_feature = mean_std(fids_per_feature);
    row.diversity = mean_std(diversities);
    row.accuracy = static_cast<double>(right) / static_cast<double>(seen);
    row.motions = motions;
  }
};

// The real-motion row: held-out windows drawn per style and repeat as the
// generated sets are; accuracy over every held-out window. Styles without a
// held-out clip are added to `missing`.
GenerationRow real_motion_row(const TrainedStyleClassifier& classifier, const RealWindows& real,
                              const std::vector<std::string>& styles, const GenerationEvalOptions& o,
                              WorkCounter& work, std::vector<std::string>& missing) {
  const int64_t S = static_cast<int64_t>(styles.size());
  GenerationRow row;
  row.label = "Real motion";
  RepeatedScores scores;
  std::vector<torch::Tensor> held_all(S);
  for (int64_t s = 0; s < S; ++s) {
    if (real.held[s].empty()) {
      // The split is by clip, not stratified: a style may have no held-out clip.
      missing.push_back(styles[s]);
      continue;
    }
    held_all[s] = torch::cat(real.held[s], 0);
    torch::Tensor logits = style_logits(classifier, held_all[s]);
    scores.right += logits.argmax(1).eq(classifier.class_index(styles[s])).sum().item<int64_t>();
    scores.seen += logits.size(0);
  }
  if (scores.seen == 0) {
    throw Error("eval-gen: no held-out window of the classifier " + classifier.dir.string() +
                " in the data (its held-out clips are all shorter than " +
                std::to_string(classifier.config.window_frames) + " frames)");
  }
  for (int64_t r = 0; r < o.repeats; ++r) {
    std::vector<torch::Tensor> features, per_style;
    for (int64_t s = 0; s < S; ++s) {
      if (held_all[s].defined()) {
        torch::Tensor pick = held_all[s].index_select(0, draw(held_all[s].size(0), o.count, mix_seed(o.seed, r, s)));
        per_style.push_back(pick);
        features.push_back(style_features(classifier, pick));
      }
      work.step("real motion");
    }
    scores.add_set(features, per_style, real.reference);
  }
  scores.into(row);
  PhysicalAccumulators physical;
  const auto feet = select_feet(real.held_clips.front()->skeleton, o.foot_patterns);
  for (const auto* clip : real.held_clips) physical.add(make_motion(*clip, feet));
  physical.into(row);
  return row;
}

// One run at one DDIM step count: `o.count` motions per style and repeat,
// the first classifier window of each scored.
GenerationRow generated_row(const TrainedStyleClassifier& classifier, diffusion::DiffusionRun& run, int64_t steps,
                            const torch::Tensor& reference, const std::vector<std::string>& styles,
                            const GenerationEvalOptions& o, WorkCounter& work) {
  const int64_t T = classifier.config.window_frames;
  const double fps = classifier.options.fps;
  GenerationRow row;
  row.label = row_label(run);
  row.variant = run.variant();
  row.run = run.dir.string();
  row.phase_transform = run.phase_transform();
  row.steps = steps;
  RepeatedScores scores;
  double sampling_seconds = 0.0;
  PhysicalAccumulators physical;
  std::vector<int64_t> feet;
  for (int64_t r = 0; r < o.repeats; ++r) {
    std::vector<torch::Tensor> features, per_style;
    for (size_t s = 0; s < styles.size(); ++s) {
      diffusion::GenerateRequest request;
      request.style = styles[s];
      request.count = o.count;
      request.seconds = static_cast<double>(T + 1) / fps;  // at least one classifier window
      request.fps = fps;
      request.sampling.steps = steps;
      request.sampling.eta = o.eta;
      request.sampling.guidance = o.guidance;
      request.sampling.seed = mix_seed(o.seed, r, static_cast<int64_t>(s));
      const auto t0 = std::chrono::steady_clock::now();
      auto motions = diffusion::generate(run, request);
      sampling_seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      std::vector<torch::Tensor> windows;
      for (const auto& m : motions) {
        torch::Tensor w = clip_style_windows(classifier, m.clip);
        if (w.size(0) == 0) {
          throw Error("eval-gen: " + run.dir.string() + " generated " + std::to_string(m.clip.num_frames()) +
                      " frames, fewer than the classifier's window of " + std::to_string(T));
        }
        windows.push_back(w.slice(0, 0, 1));
        if (feet.empty()) feet = select_feet(m.clip.skeleton, o.foot_patterns);
        physical.add(make_motion(m.clip, feet));
      }
      torch::Tensor x = torch::cat(windows, 0);
      per_style.push_back(x);
      features.push_back(style_features(classifier, x));
      StyleClassifier model = classifier.model;  // a shared handle: the module is not const
      torch::NoGradGuard no_grad;
      torch::Tensor logits = model->classify_features(features.back().to(classifier.device)).to(torch::kCPU);
      scores.right += logits.argmax(1).eq(classifier.class_index(styles[s])).sum().item<int64_t>();
      scores.seen += logits.size(0);
      work.step(row.run + " @" + std::to_string(steps) + " steps");
    }
    scores.add_set(features, per_style, reference);
  }
  scores.into(row);
  row.seconds_per_motion = sampling_seconds / static_cast<double>(scores.seen);
  physical.into(row);
  return row;
}

// Table 6 pairs (row without the phase transform, row with it) at `steps`:
// runs that differ only in the phase transform; -1 for a missing row.
std::vector<std::pair<int64_t, int64_t>> phase_ablation_pairs(const std::vector<diffusion::DiffusionRun*>& runs,
                                                              const std::vector<GenerationRow>& rows, int64_t steps) {
  auto row_of = [&](const diffusion::DiffusionRun& run) {
    for (size_t q = 0; q < rows.size(); ++q) {
      if (rows[q].run == run.dir.string() && rows[q].steps == steps) return static_cast<int64_t>(q);
    }
    return int64_t{-1};
  };
  std::vector<std::pair<int64_t, int64_t>> pairs;
  for (auto* without : runs) {
    for (auto* with : runs) {
      if (without->phase_transform() || !differ_only_in_phase_transform(*without, *with)) continue;
      pairs.emplace_back(row_of(*without), row_of(*with));
    }
  }
  return pairs;
}

}  // namespace

GenerationResults evaluate_generation(const TrainedStyleClassifier& classifier, const std::vector<data::Clip>& clips,
                                      std::vector<diffusion::DiffusionRun*> runs, const GenerationEvalOptions& o,
                                      const GenerationProgress& progress) {
  validate_generation_eval_options(o);
  if (runs.empty()) throw Error("eval-gen: no diffusion run given");
  GenerationResults results;
  results.classifier_dir = classifier.dir.string();
  results.classifier_heldout_accuracy = classifier.heldout_accuracy;
  results.main_steps = *std::max_element(o.steps.begin(), o.steps.end());
  results.styles = shared_styles(classifier, runs);
  const RealWindows real = real_windows(classifier, clips, results.styles);
  results.reference_windows = real.reference.size(0);

  const int64_t rows = 1 + static_cast<int64_t>(runs.size() * o.steps.size());
  WorkCounter work{progress, rows * o.repeats * static_cast<int64_t>(results.styles.size())};
  results.real = real_motion_row(classifier, real, results.styles, o, work, results.real_missing_styles);
  for (auto* run : runs) {
    const auto& train_skeleton = run->ae.skeletons.front().skeleton;
    if (train_skeleton.names != classifier.joint_names || train_skeleton.parents != classifier.parents) {
      throw Error("eval-gen: " + run->dir.string() + " generates a skeleton of " +
                  std::to_string(train_skeleton.num_joints()) + " joints, not the one the classifier " +
                  classifier.dir.string() + " reads");
    }
    for (int64_t steps : o.steps)
      results.rows.push_back(generated_row(classifier, *run, steps, real.reference, results.styles, o, work));
  }
  results.phase_ablation = phase_ablation_pairs(runs, results.rows, results.main_steps);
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
