// funphase synth: write clips of the embedded synthetic gait set as BVH, so
// the demo and users have motion with known stride frequencies to look at.
#include <cstdio>

#include "app_common.h"
#include "command.h"
#include "funphase/core/error.h"
#include "funphase/data/synthetic.h"

namespace funphase::cli::cmd_synth {
namespace {

struct SynthArgs {
  std::string style = "walk", out;
  double seconds = 8.0, fps = 60.0, heading_deg = 0.0;
  uint64_t seed = 0;
};

std::function<int()> setup(CLI::App& sub) {
  auto a = std::make_shared<SynthArgs>();
  std::string names;
  for (const auto& s : data::default_gait_styles()) names += (names.empty() ? "" : ", ") + s.name;
  sub.add_option("--style", a->style, "gait style: " + names)->capture_default_str();
  sub.add_option("--seconds", a->seconds, "clip length")->capture_default_str()->check(CLI::PositiveNumber);
  sub.add_option("--fps", a->fps, "frame rate")->capture_default_str()->check(CLI::PositiveNumber);
  sub.add_option("--heading", a->heading_deg, "walking direction, degrees about +Y from +Z")->capture_default_str();
  sub.add_option("--seed", a->seed, "seed")->capture_default_str();
  sub.add_option("--out", a->out, "BVH file to write")->required();
  return [a, names] {
    for (const auto& style : data::default_gait_styles()) {
      if (style.name != a->style) continue;
      auto clip = data::synthesize_gait(style, a->seconds, a->fps, a->seed, a->heading_deg * M_PI / 180.0);
      write_clip(a->out, clip);
      std::printf("style %s: stride frequency %s Hz\n", style.name.c_str(), clip.labels.at("stride_hz").c_str());
      return 0;
    }
    throw Error("--style: unknown style '" + a->style + "' (known: " + names + ")");
  };
}

}  // namespace

FUNPHASE_COMMAND("synth", "Write a synthetic biped gait with a known stride frequency as BVH", 25, setup);

}  // namespace funphase::cli::cmd_synth
