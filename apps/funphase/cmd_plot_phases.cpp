// funphase plot-phases: per-channel phase shift, amplitude, frequency and
// offset of a motion over time (one window centred on every frame), as PNG.
#include <cstdio>
#include <sstream>

#include "app_common.h"
#include "command.h"
#include "funphase/core/error.h"
#include "funphase/runtime/runtime.h"
#include "funphase/train/clip_codec.h"
#include "funphase/viz/plots.h"

namespace funphase::cli::cmd_plot_phases {
namespace {

struct Args {
  std::string run, input, out, channels, device = "cpu", size = "1600x1100";
};

std::function<int()> setup(CLI::App& sub) {
  auto a = std::make_shared<Args>();
  sub.add_option("run", a->run, "run folder of a trained FunPhase model")->required();
  sub.add_option("input", a->input, "BVH file (one clip)")->required();
  sub.add_option("--out", a->out, "PNG to write")->required();
  sub.add_option("--channels", a->channels, "channels to draw, e.g. 0,1,5 (default: all)");
  sub.add_option("--size", a->size, "image size WIDTHxHEIGHT in pixels")->capture_default_str();
  sub.add_option("--device", a->device, "cpu, cuda, cuda:N or auto")->capture_default_str();
  return [a] {
    const auto size = viz::parse_size(a->size, "--size");
    auto trained = train::load_trained_model(a->run, parse_device(a->device));
    const int64_t C = trained.config.model.channels;
    std::vector<int64_t> picked;
    std::stringstream ss(a->channels);
    for (std::string item; std::getline(ss, item, ',');) {
      char* end = nullptr;
      long c = std::strtol(item.c_str(), &end, 10);
      if (item.empty() || *end != '\0' || c < 0 || c >= C) {
        throw Error("--channels: '" + item + "' is not a channel of this run (0 to " + std::to_string(C - 1) + ")");
      }
      picked.push_back(c);
    }
    auto clip = read_clip(a->input);
    auto track = train::phase_track(trained, clip);
    if (!picked.empty()) {
      auto idx = torch::tensor(picked, torch::kInt64);
      track.shift = track.shift.index_select(1, idx);
      track.amplitude = track.amplitude.index_select(1, idx);
      track.frequency = track.frequency.index_select(1, idx);
      track.offset = track.offset.index_select(1, idx);
    }
    const std::string stem = std::filesystem::path(a->input).stem().string();
    viz::plot_phase_parameters(track.shift, track.amplitude, track.frequency, track.offset, track.fps,
                               stem + ": per-frame phase parameters", a->out, size);
    std::printf("wrote %s (%lld channels, %lld frames at %g fps)\n", a->out.c_str(),
                static_cast<long long>(track.shift.size(1)), static_cast<long long>(track.shift.size(0)), track.fps);
    return 0;
  };
}

}  // namespace

FUNPHASE_COMMAND("plot-phases", "Plot per-channel phase, amplitude, frequency and offset over time (PNG)", 91, setup);

}  // namespace funphase::cli::cmd_plot_phases
