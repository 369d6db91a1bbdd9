// funphase eval-inbetween: Table 7 of the paper: rebuild windows from
// keyframes every K frames, by each run and by SLERP, on held-out data.
#include <cstdio>
#include <sstream>

#include <nlohmann/json.hpp>

#include "command.h"
#include "funphase/core/atomic_file.h"
#include "funphase/core/error.h"
#include "funphase/runtime/runtime.h"
#include "funphase/data/cache.h"
#include "funphase/train/inbetween_eval.h"

namespace funphase::cli::cmd_eval_inbetween {
namespace {

struct EvalInbetweenArgs {
  std::vector<std::string> runs;
  std::string data, split = "test", out, device = "cpu", format = "auto";
  std::vector<int64_t> distances{25, 15, 10, 5};
  int64_t window = 50, max_windows = 512;
};

data::Split parse_split(const std::string& s) {
  for (auto split : {data::Split::Train, data::Split::Val, data::Split::Test}) {
    if (s == data::split_name(split)) return split;
  }
  throw Error("--split: expected train, val or test, got '" + s + "'");
}

int run(const EvalInbetweenArgs& a) {
  const auto split = parse_split(a.split);
  data::LoadOptions load;
  load.format = data::parse_format(a.format);
  auto clips = data::load_clips_cached(a.data, load).clips;
  nlohmann::json results = nlohmann::json::array();
  // Markdown: mean joint position error (cm) per keyframe distance.
  std::ostringstream header, rule;
  header << "| method (position error, cm) |";
  rule << "|---|";
  for (auto d : a.distances) {
    header << " K=" << d << " |";
    rule << "---|";
  }
  std::printf("%s\n%s\n", header.str().c_str(), rule.str().c_str());
  bool slerp_printed = false;
  for (const auto& run_dir : a.runs) {
    auto trained = train::load_trained_model(run_dir, parse_device(a.device));
    auto rows = train::evaluate_inbetween(trained, clips, split, a.distances, a.window, a.max_windows);
    if (!slerp_printed) {
      std::printf("| SLERP |");
      for (const auto& r : rows) std::printf(" %.2f |", r.slerp_position_cm);
      std::printf("\n");
      slerp_printed = true;
    }
    const char* kind = trained.config.model.use_phase ? "FunPhase" : "Function AE";
    std::printf("| %s (%s) |", run_dir.c_str(), kind);
    for (const auto& r : rows) std::printf(" %.2f |", r.model_position_cm);
    std::printf("\n| %s (%s), keyframes enforced |", run_dir.c_str(), kind);
    for (const auto& r : rows) std::printf(" %.2f |", r.enforced_position_cm);
    std::printf("\n");
    for (const auto& r : rows) {
      results.push_back({{"run", run_dir},
                         {"method", trained.config.model.use_phase ? "FunPhase" : "Function AE"},
                         {"keyframe_distance", r.keyframe_distance},
                         {"model_position_cm", r.model_position_cm},
                         {"slerp_position_cm", r.slerp_position_cm},
                         {"model_rotation_rad", r.model_rotation_rad},
                         {"slerp_rotation_rad", r.slerp_rotation_rad},
                         {"enforced_position_cm", r.enforced_position_cm},
                         {"enforced_rotation_rad", r.enforced_rotation_rad},
                         {"windows", r.windows}});
    }
  }
  if (!a.out.empty()) {
    nlohmann::json doc{{"data", a.data}, {"split", a.split}, {"window_frames", a.window}, {"results", results}};
    write_text_atomically(a.out, doc.dump(2) + "\n");
    std::printf("wrote %s\n", a.out.c_str());
  }
  return 0;
}

std::function<int()> setup(CLI::App& sub) {
  auto a = std::make_shared<EvalInbetweenArgs>();
  sub.add_option("runs", a->runs, "run folders to compare")->required();
  sub.add_option("--data", a->data, "motion folder (split as each run's dataset was)")->required();
  sub.add_option("--split", a->split, "train, val or test")->capture_default_str();
  sub.add_option("--distances", a->distances, "keyframe distances")->delimiter(',')->capture_default_str();
  sub.add_option("--window", a->window, "window length in frames (paper: 50)")->capture_default_str()
      ->check(CLI::Range(int64_t{2}, int64_t{100000}));
  sub.add_option("--max-windows", a->max_windows, "at most this many windows, spread evenly")->capture_default_str();
  sub.add_option("--format", a->format, "dataset format (auto, bandai, 100style, dog, generic)")->capture_default_str();
  sub.add_option("--out", a->out, "results JSON to write");
  sub.add_option("--device", a->device, "cpu, cuda, cuda:N or auto")->capture_default_str();
  return [a] { return run(*a); };
}

}  // namespace

FUNPHASE_COMMAND("eval-inbetween", "Keyframe in-betweening error of runs against SLERP (paper Table 7)", 50, setup);

}  // namespace funphase::cli::cmd_eval_inbetween
