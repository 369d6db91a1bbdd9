// funphase eval-zoo: Table 3 of the paper (AnyTop's coverage and diversity
// metrics) for generated motion of several characters, each against that
// character's real motion. Any generator's BVH files can be scored.
#include <cmath>
#include <cstdio>
#include <filesystem>

#include <nlohmann/json.hpp>

#include "command.h"
#include "funphase/core/atomic_file.h"
#include "funphase/core/error.h"
#include "funphase/core/text.h"
#include "funphase/data/cache.h"
#include "funphase/data/resample.h"
#include "funphase/data/sources.h"
#include "funphase/eval/zoo_metrics.h"

namespace funphase::cli::cmd_eval_zoo {
namespace {

struct EvalZooArgs {
  std::vector<std::string> generated, real, names;
  std::string out, label = "generated", format = "auto";
  double fps = 0;  // 0: the generated motion's own rate
  eval::ZooMetricOptions options;
};

// Every clip of `dir` (one skeleton), as scaled positions at `fps` (0: the
// clips' own rate, which must be one for all of them).
struct Character {
  std::vector<eval::ZooMotion> motions;
  motion::Skeleton skeleton;
  double fps = 0;
};

Character read_character(const std::string& dir, const std::string& format, double fps, bool cached) {
  data::LoadOptions load;
  load.format = data::parse_format(format);
  data::CacheOptions cache;
  cache.enabled = cached;
  auto clips = data::load_clips_cached(dir, load, cache).clips;
  if (clips.empty()) throw Error(dir + ": no motion clips");
  Character c;
  c.skeleton = clips.front().skeleton;
  c.fps = fps > 0 ? fps : clips.front().fps;
  for (const auto& clip : clips) {
    if (!clip.skeleton.same_topology(c.skeleton)) {
      throw Error(clip.source + ": its skeleton differs from " + clips.front().source +
                  "'s: one character per folder (" + dir + ")");
    }
    if (fps <= 0 && clip.fps != c.fps) {
      throw Error(format_text("%s: %g fps where %s has %g: the generated motions of one character need one rate "
                              "(or pass --fps)",
                              clip.source.c_str(), clip.fps, clips.front().source.c_str(), c.fps));
    }
    c.motions.push_back(eval::zoo_motion(clip.fps == c.fps ? clip : data::resample(clip, c.fps)));
  }
  return c;
}

eval::ZooScores score_character(const EvalZooArgs& a, size_t i) {
  const auto gen = read_character(a.generated[i], "auto", a.fps, /*cached=*/false);
  const auto real = read_character(a.real[i], a.format, gen.fps, /*cached=*/true);
  if (!gen.skeleton.same_topology(real.skeleton)) {
    throw Error(a.generated[i] + ": the generated skeleton (" + std::to_string(gen.skeleton.num_joints()) +
                " joints) is not the one of " + a.real[i] + " (" + std::to_string(real.skeleton.num_joints()) +
                " joints)");
  }
  auto scores = eval::zoo_scores(gen.motions, real.motions, a.options);
  scores.character = i < a.names.size() ? a.names[i] : data::default_source_name(a.real[i]);
  std::fprintf(stderr, "funphase eval-zoo: %s: %lld generated motions, %lld real at %g fps: coverage %.1f %%\n",
               scores.character.c_str(), static_cast<long long>(scores.generated_motions),
               static_cast<long long>(scores.real_motions), gen.fps, 100.0 * scores.coverage);
  return scores;
}

int run(const EvalZooArgs& a) {
  if (a.generated.size() != a.real.size()) {
    throw Error("give one --real folder for each --generated folder (" + std::to_string(a.generated.size()) +
                " --generated, " + std::to_string(a.real.size()) + " --real)");
  }
  if (!a.names.empty() && a.names.size() != a.generated.size()) throw Error("give one --name per character, or none");
  if (!(a.fps >= 0) || !std::isfinite(a.fps)) throw Error("--fps must be >= 0 (0: the generated motion's own rate)");
  eval::validate_zoo_options(a.options);
  std::vector<eval::ZooScores> characters;
  for (size_t i = 0; i < a.generated.size(); ++i) characters.push_back(score_character(a, i));
  const auto summary = eval::zoo_summary(std::move(characters));
  const std::string md = eval::zoo_markdown(summary, a.label, a.options);
  std::printf("%s", md.c_str());
  if (!a.out.empty()) {
    namespace fs = std::filesystem;
    fs::create_directories(a.out);
    write_text_atomically(fs::path(a.out) / "results.md", md);
    write_text_atomically(fs::path(a.out) / "results.json", eval::zoo_json(summary, a.options).dump(2) + "\n");
  }
  return 0;
}

std::function<int()> setup(CLI::App& sub) {
  auto a = std::make_shared<EvalZooArgs>();
  sub.add_option("--generated", a->generated, "folder of one character's generated BVH files; repeatable")
      ->required();
  sub.add_option("--real", a->real, "that character's real motion folder (or BVH file); one per --generated")
      ->required();
  sub.add_option("--name", a->names, "character names for the table, one per --generated (default: the --real folder's)");
  sub.add_option("--label", a->label, "method name for the summary row")->capture_default_str();
  sub.add_option("--format", a->format, "format of the --real folders (auto, bvh, bandai, mann, 100style, ...)")
      ->capture_default_str();
  sub.add_option("--fps", a->fps, "rate both sides are resampled to (0: the generated motion's own)")
      ->capture_default_str();
  sub.add_option("--window", a->options.window, "frames per compared window (AnyTop's tmin)")->capture_default_str();
  sub.add_option("--stride", a->options.stride, "frames between window starts")->capture_default_str();
  sub.add_option("--real-stride", a->options.real_stride, "frames between real window starts (0: --stride)")
      ->capture_default_str();
  sub.add_option("--threshold", a->options.threshold, "coverage threshold, in mean bone lengths")
      ->capture_default_str();
  sub.add_option("--out", a->out, "folder for results.md and results.json");
  return [a] { return run(*a); };
}

}  // namespace

FUNPHASE_COMMAND("eval-zoo", "Table 3: coverage and diversity of generated motion per character (AnyTop's metrics)", 62,
                 setup);

}  // namespace funphase::cli::cmd_eval_zoo
