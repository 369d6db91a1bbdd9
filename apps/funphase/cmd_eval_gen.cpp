// funphase eval-gen: the generation comparison of the paper (Table 2, Table 6
// and sampling time per DDIM step count) for diffusion runs, judged by a
// style classifier (train-classifier) against the real motion of --data.
#include <cstdio>
#include <filesystem>
#include <sstream>

#include <nlohmann/json.hpp>

#include "command.h"
#include "funphase/core/atomic_file.h"
#include "funphase/core/error.h"
#include "funphase/core/progress.h"
#include "funphase/runtime/runtime.h"
#include "funphase/data/cache.h"
#include "funphase/eval/generation_eval.h"

namespace funphase::cli::cmd_eval_gen {
namespace {

struct EvalGenArgs {
  std::string data, classifier, out, device = "cpu", format = "auto", label_pattern;
  std::vector<std::string> runs;
  int threads = 0;
  eval::GenerationEvalOptions options;
};

int run(const EvalGenArgs& a) {
  // 0 keeps the global --threads (1 unless given), so a run's thread count
  // is said once, not twice.
  const int threads = a.threads > 0 ? configure_threads(a.threads) : thread_count();
  eval::validate_generation_eval_options(a.options);
  const auto device = parse_device(a.device);
  auto classifier = eval::load_style_classifier(a.classifier, device);
  std::vector<diffusion::DiffusionRun> runs;
  runs.reserve(a.runs.size());
  for (const auto& dir : a.runs) runs.push_back(diffusion::load_diffusion_run(dir, device));
  data::LoadOptions load;
  load.format = data::parse_format(a.format);
  load.label_pattern = a.label_pattern;
  if (!a.label_pattern.empty()) load.label_kind = classifier.options.label_kind;
  auto clips = data::load_clips_cached(a.data, load).clips;
  std::printf("funphase eval-gen: %zu clips from %s, classifier %s (%zu styles), %zu runs\n", clips.size(),
               a.data.c_str(), a.classifier.c_str(), classifier.classes.size(), runs.size());
  std::vector<diffusion::DiffusionRun*> pointers;
  for (auto& r : runs) pointers.push_back(&r);

  std::unique_ptr<Progress> bar;
  auto progress = [&](const std::string& what, int64_t done, int64_t total) {
    if (!bar) bar = std::make_unique<Progress>("eval-gen", 0, total, stderr, 1);
    bar->update(done - 1, what);
  };
  auto results = eval::evaluate_generation(classifier, clips, pointers, a.options, progress);
  if (bar) bar->finish();

  std::ostringstream preamble;
  preamble << "Data `" << a.data << "`; classifier `" << a.classifier << "`; " << a.options.count
           << " motions per style and repeat, " << a.options.repeats << " repeats, DDIM eta " << a.options.eta
           << ", guidance " << a.options.guidance << ", seed " << a.options.seed << "; device " << a.device << ", "
           << threads << " threads.";
  const std::string md = eval::generation_markdown(results, preamble.str());
  nlohmann::json doc = eval::generation_json(results);
  doc["data"] = a.data;
  doc["count"] = a.options.count;
  doc["repeats"] = a.options.repeats;
  doc["steps"] = a.options.steps;
  doc["eta"] = a.options.eta;
  doc["guidance"] = a.options.guidance;
  doc["seed"] = a.options.seed;
  const std::filesystem::path out(a.out);
  write_text_atomically(out / "results.md", md);
  write_text_atomically(out / "results.json", doc.dump(2) + "\n");
  std::printf("%s\nwrote %s and %s\n", md.c_str(), (out / "results.md").c_str(), (out / "results.json").c_str());
  return 0;
}

std::function<int()> setup(CLI::App& sub) {
  auto a = std::make_shared<EvalGenArgs>();
  auto& o = a->options;
  sub.add_option("--data", a->data, "the labelled motion folder the classifier was trained on")->required();
  sub.add_option("--classifier", a->classifier, "style classifier folder (funphase train-classifier)")->required();
  sub.add_option("--diffusion", a->runs, "diffusion run folders (funphase train-diffusion)")->required()
      ->expected(1, -1);
  sub.add_option("--out", a->out, "folder for results.md and results.json")->required();
  sub.add_option("--count", o.count, "motions per style and repeat")->capture_default_str();
  sub.add_option("--repeats", o.repeats, "repeats for the ± of FID and diversity")->capture_default_str();
  sub.add_option("--steps", o.steps, "DDIM step counts, e.g. 25,100,900")->delimiter(',')->capture_default_str();
  sub.add_option("--eta", o.eta, "DDIM eta (0: deterministic)")->capture_default_str();
  sub.add_option("--guidance", o.guidance, "classifier-free guidance scale (1: off)")->capture_default_str();
  sub.add_option("--seed", o.seed, "sampling seed")->capture_default_str();
  sub.add_option("--format", a->format, "dataset format (auto, bandai, 100style, dog, generic, synthetic)")
      ->capture_default_str();
  sub.add_option("--label-pattern", a->label_pattern, "generic folders: regex with one capture group for the label");
  sub.add_option("--device", a->device, "cpu, cuda, cuda:N or auto")->capture_default_str();
  sub.add_option("--threads", a->threads, "CPU threads (0: the global --threads)")->capture_default_str();
  return [a] { return run(*a); };
}

}  // namespace

FUNPHASE_COMMAND("eval-gen", "Generation metrics of diffusion runs (paper Tables 2 and 6, DDIM steps)", 66, setup);

}  // namespace funphase::cli::cmd_eval_gen
