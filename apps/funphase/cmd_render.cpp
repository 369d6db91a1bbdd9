// funphase render: stick figures of one or more BVH files side by side in a
// video (MP4 or GIF) from a fixed three-quarter camera, through ffmpeg.
#include <cstdio>
#include <sstream>

#include "app_common.h"
#include "command.h"
#include "funphase/core/error.h"
#include "funphase/core/progress.h"
#include "funphase/viz/plots.h"
#include "funphase/viz/stick_video.h"

namespace funphase::cli::cmd_render {
namespace {

struct Args {
  std::vector<std::string> inputs;
  std::string out, labels, size = "480x480";
  double fps = 30;
};

std::function<int()> setup(CLI::App& sub) {
  auto a = std::make_shared<Args>();
  sub.add_option("inputs", a->inputs, "BVH files, drawn left to right")->required();
  sub.add_option("--out", a->out, "video to write: .mp4 (H.264) or .gif")->required();
  sub.add_option("--fps", a->fps, "video frame rate (every motion plays in real time)")->capture_default_str();
  sub.add_option("--size", a->size, "size of each motion's panel, WIDTHxHEIGHT in pixels")->capture_default_str();
  sub.add_option("--labels", a->labels, "comma-separated panel titles (default: file names)");
  return [a] {
    const auto size = viz::parse_size(a->size, "--size");
    if (!(a->fps > 0 && a->fps <= 240)) throw Error("--fps: " + std::to_string(a->fps) + " is not in (0, 240]");
    std::vector<std::string> labels;
    std::stringstream ss(a->labels);
    for (std::string l; std::getline(ss, l, ',');) labels.push_back(l);
    if (!a->labels.empty() && labels.size() != a->inputs.size()) {
      throw Error("--labels: " + std::to_string(labels.size()) + " labels for " + std::to_string(a->inputs.size()) +
                  " files");
    }
    std::vector<viz::StickMotion> motions;
    for (size_t i = 0; i < a->inputs.size(); ++i) {
      auto clip = read_clip(a->inputs[i]);
      motions.push_back(viz::stick_motion(
          clip, labels.empty() ? std::filesystem::path(a->inputs[i]).filename().string() : labels[i]));
    }
    viz::VideoOptions options;
    options.fps = a->fps;
    options.panel_width = size.width;
    options.height = size.height;
    const int64_t frames = viz::video_frame_count(motions, options);
    Progress bar("render", 0, frames);
    options.progress = [&bar](int64_t done, int64_t) { bar.update(done - 1, ""); };
    viz::write_stick_video(motions, a->out, options);
    bar.finish();
    // H.264 4:2:0 needs even sizes: write_stick_video rounds MP4 panels up.
    const bool mp4 = std::filesystem::path(a->out).extension() != ".gif";
    const int w = (size.width + (mp4 ? size.width % 2 : 0)) * static_cast<int>(motions.size());
    const int h = size.height + (mp4 ? size.height % 2 : 0);
    std::printf("wrote %s (%zu motion%s, %lld frames at %g fps, %dx%d)\n", a->out.c_str(), motions.size(),
                motions.size() == 1 ? "" : "s",
                static_cast<long long>(frames), a->fps, w, h);
    return 0;
  };
}

}  // namespace

FUNPHASE_COMMAND("render", "Render BVH files as side-by-side stick figures into an MP4 or GIF (ffmpeg)", 95, setup);

}  // namespace funphase::cli::cmd_render
