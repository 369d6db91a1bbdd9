// funphase convert IN.bvh OUT.bvh: cut a frame range and change the frame rate.
#include <cmath>
#include <iostream>

#include "command.h"
#include "funphase/core/error.h"
#include "funphase/data/clip.h"
#include "funphase/data/resample.h"
#include "funphase/io/bvh.h"

namespace funphase::cli {
namespace {

namespace fs = std::filesystem;

struct ConvertOptions {
  std::string input;
  std::string output;
  double fps = 0;
  int64_t start_frame = 0;
  int64_t end_frame = -1;
};

std::function<int()> setup(CLI::App& app) {
  auto o = std::make_shared<ConvertOptions>();
  app.add_option("input", o->input, "BVH file to read")->required();
  app.add_option("output", o->output, "BVH file to write (atomically; folders are created)")->required();
  app.add_option("--fps", o->fps, "resample to this frame rate (SLERP rotations, linear root); 0 keeps the input's")
      ->capture_default_str();
  app.add_option("--start-frame", o->start_frame, "first input frame to keep (0-based)")->capture_default_str();
  app.add_option("--end-frame", o->end_frame, "input frame to stop before (exclusive); -1 = the end")
      ->capture_default_str();
  app.footer(
      "The cut uses the input's frame numbers, then the result is resampled. The output has a 6-channel root and\n"
      "3 rotation channels per joint; a static single-child ROOT (Bandai Namco's joint_Root) is folded into its child.");
  return [o] {
    if (!fs::is_regular_file(o->input)) throw Error(o->input + ": no such file");
    if (o->fps < 0 || !std::isfinite(o->fps)) throw Error("--fps must be positive (or 0 to keep the input's)");
    io::Bvh bvh = io::read_bvh(o->input);
    data::Clip clip = data::clip_from_bvh(bvh, fs::path(o->input).stem().string(), o->input);
    const int64_t end = o->end_frame < 0 ? clip.num_frames() : o->end_frame;
    if (o->start_frame < 0 || end > clip.num_frames() || o->start_frame >= end)
      throw Error(o->input + ": frame range [" + std::to_string(o->start_frame) + ", " + std::to_string(end) +
                  ") is not inside its " + std::to_string(clip.num_frames()) + " frames");
    clip = data::cut(clip, o->start_frame, end);
    if (o->fps > 0 && o->fps != clip.fps) clip = data::resample(clip, o->fps);
    io::write_bvh(o->output, data::clip_to_bvh(clip));
    std::cout << "wrote " << o->output << ": " << clip.num_frames() << " frames at " << clip.fps << " fps, "
              << clip.num_joints() << " joints\n";
    return 0;
  };
}

}  // namespace

FUNPHASE_COMMAND("convert", "Cut and resample a BVH file", 11, setup);

}  // namespace funphase::cli
