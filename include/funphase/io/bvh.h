// BVH motion capture files: a faithful in-memory form (every channel kept,
// in file order), a reader that rejects bad input with file:line messages,
// and a writer whose output re-reads to the same channels (to 1e-4).
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

#include "funphase/motion/skeleton.h"

namespace funphase::io {

enum class Channel : uint8_t { Xposition, Yposition, Zposition, Xrotation, Yrotation, Zrotation };

const char* channel_name(Channel c);
bool is_rotation(Channel c);

struct BvhJoint {
  std::string name;
  int64_t parent = -1;                       // index into Bvh::joints; -1 for a ROOT
  motion::Vec3 offset{0, 0, 0};              // OFFSET, file units (cm in our data)
  std::vector<Channel> channels;             // CHANNELS in file order (0 to 6; typically 3 or 6)
  std::vector<motion::Vec3> end_sites;       // OFFSETs of End Site blocks directly under this joint
};

struct Bvh {
  std::vector<BvhJoint> joints;              // depth-first file order; several ROOTs allowed
  double frame_time = 1.0 / 30.0;            // seconds per frame, > 0
  int64_t num_frames = 0;
  // Row-major [num_frames, num_channels()] channel values in file order;
  // positions in file units, rotations in DEGREES.
  std::vector<double> values;

  int64_t num_channels() const;
  // Index of the first value of `joint`'s channels within a frame row.
  int64_t channel_offset(int64_t joint) const;
  double value(int64_t frame, int64_t column) const { return values[frame * num_channels() + column]; }
  // Names/parents/offsets/end sites/euler orders as a motion::Skeleton.
  // A joint without rotation channels gets "ZXY" (unused).
  motion::Skeleton skeleton() const;
};

// Limits that keep a corrupt header from asking for absurd memory, sized
// for real motion capture with room to spare (the largest file of
// ../shared/data has 31 joints and 34,800 frames). Each error names the limit
// it hit; the funphase CLI raises each with its flag: --bvh-max-frames,
// --bvh-max-joints, --bvh-max-joint-frames, --bvh-max-values, --bvh-max-frame-time.
struct BvhLimits {
  int64_t max_joints = 1024;                // ROOT and JOINT blocks
  int64_t max_frames = 1'000'000;           // Frames: (over 4 hours at 60 fps)
  int64_t max_joint_frames = 20'000'000;    // frames x joints, channel-less joints included: what a
                                            // clip of the file costs (72 bytes each as matrices)
  int64_t max_values = 100'000'000;         // frames x channels: the values held (8 bytes each)
  double max_frame_time = 10.0;             // seconds per frame
};

// The limits parse_bvh and read_bvh use when none are passed: BvhLimits{}
// until set_default_bvh_limits replaces them. Set once at start-up (the CLI
// does it from its flags), before any thread reads files.
const BvhLimits& default_bvh_limits();
void set_default_bvh_limits(const BvhLimits& limits);

// Parses BVH text. `source_name` names the input in errors. Throws
// funphase::InputError ("<source>:<line>: <problem>") for any malformed input:
// truncated file, missing MOTION, bad tokens, fewer values than channels,
// non-finite values, duplicate joint names, zero frames, counts over limits,
// binary content. Accepts CRLF, tabs, trailing whitespace, any Euler order,
// 0-6 channels per joint, End Sites, several ROOTs.
Bvh parse_bvh(std::string_view text, const std::string& source_name,
              const BvhLimits& limits = default_bvh_limits());
Bvh read_bvh(const std::filesystem::path& path, const BvhLimits& limits = default_bvh_limits());

// Text form: tab-indented hierarchy, LF endings, values with enough digits
// that parse_bvh(format_bvh(b)) reproduces every value to 1e-4.
std::string format_bvh(const Bvh& bvh);
// Writes atomically (temporary file + rename).
void write_bvh(const std::filesystem::path& path, const Bvh& bvh);

}  // namespace funphase::io
