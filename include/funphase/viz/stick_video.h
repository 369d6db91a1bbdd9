// Stick-figure videos of one or more motions side by side, drawn with cairo
// and encoded by Debian's ffmpeg (MP4/H.264 or GIF with a per-video palette).
//
// Camera: orthographic, a fixed three-quarter view (azimuth 35° about +Y from
// the +Z side, 15° above the ground). One scale for every panel, chosen so
// the tallest pose of every motion fits its panel; a panel's horizontal centre
// stays fixed when the whole trajectory fits at that scale and follows the
// root otherwise (long walks), with ground marks every metre so travel stays
// visible. Motions of different frame rates play in real time together:
// video frame i shows every motion at time i / fps (linear interpolation of
// joint positions; a motion that ended holds its last pose).
#pragma once

#include <cstdint>
#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include <torch/types.h>

#include "funphase/data/clip.h"

namespace funphase::viz {

// One motion to draw: global joint positions [T, J, 3] float (cm, Y up).
struct StickMotion {
  std::string label;
  torch::Tensor positions;
  std::vector<int64_t> parents;  // parents[0] == -1
  std::vector<int> side;         // per joint: -1 left, +1 right, 0 centre (colours)
  double fps = 30;
};

// Forward kinematics of `clip` with sides guessed from joint names
// ("Left"/"_L"/"L_" → left, "Right"/"_R"/"R_" → right).
StickMotion stick_motion(const data::Clip& clip, const std::string& label);

struct VideoOptions {
  double fps = 30;        // output frame rate
  int panel_width = 480;  // pixels per motion
  int height = 480;
  // Called after each frame is handed to ffmpeg with (frames done, frames in
  // all); empty: nothing is shown. The library reports, the CLI draws.
  std::function<void(int64_t, int64_t)> progress;
};

// The view's screen axes: x right, y up, both in cm; depth grows away from
// the camera.
struct ScreenPoint {
  double x, y, depth;
};
ScreenPoint project_three_quarter(double x, double y, double z);

// Renders frame `frame` of the video into a cairo ARGB32 buffer (premultiplied,
// native endian; stride = 4 · width) of width = panel_width · motions.size().
std::vector<uint8_t> render_stick_frame(const std::vector<StickMotion>& motions, const VideoOptions& options,
                                        int64_t frame);
// Frames in the video: the longest motion's duration at options.fps (>= 1).
int64_t video_frame_count(const std::vector<StickMotion>& motions, const VideoOptions& options);

// Writes `out` (.mp4 or .gif, chosen by extension) through ffmpeg: frames go
// to a temporary file beside `out`, renamed over it once ffmpeg succeeded.
// MP4 sizes are rounded up to even numbers (H.264 4:2:0 needs them).
// Reports each frame through options.progress. Throws funphase::Error naming
// `out` on failure.
void write_stick_video(const std::vector<StickMotion>& motions, const std::filesystem::path& out,
                       const VideoOptions& options);

}  // namespace funphase::viz
