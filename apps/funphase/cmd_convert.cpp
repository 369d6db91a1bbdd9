// funphase convert IN.bvh OUT.bvh: cut a frame range and change the frame rate.
#include <cmath>
#include <iostream>

#include "command.h"
#include "funphase/core/error.h"
#include "funphase/data/bvh_edit.h"
#include "funphase/io/bvh.h"

namespace funphase::cli::cmd_convert {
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
      "The cut uses the input's frame numbers, then the result is resampled (SLERP for each joint's Euler\n"
      "rotation, linear for positions). The output keeps the input's hierarchy: joint names and order, OFFSETs,\n"
      "channel layouts and End Sites; with no options it rewrites the same values.");
  return [o] {
    if (!fs::is_regular_file(o->input)) throw Error(o->input + ": no such file");
    if (o->fps < 0 || !std::isfinite(o->fps)) throw Error("--fps must be positive (or 0 to keep the input's)");
    io::Bvh bvh = io::read_bvh(o->input);
    const int64_t end = o->end_frame < 0 ? bvh.num_frames : o->end_frame;
    bvh = data::cut_bvh(bvh, o->start_frame, end, o->input);
    if (o->fps > 0 && o->fps != data::bvh_fps(bvh)) bvh = data::resample_bvh(bvh, o->fps, o->input);
    io::write_bvh(o->output, bvh);
    std::cout << "wrote " << o->output << ": " << bvh.num_frames << " frames at " << data::bvh_fps(bvh) << " fps, "
              << bvh.joints.size() << " joints\n";
    return 0;
  };
}

}  // namespace

FUNPHASE_COMMAND("convert", "Cut and resample a BVH file", 11, setup);

}  // namespace funphase::cli::cmd_convert
