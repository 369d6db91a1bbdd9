// Editing BVH files as files (funphase convert): cutting frame ranges and
// changing the frame rate while the hierarchy stays exactly the input's: joint
// names, order, OFFSETs, channel layouts and End Sites. The fold of a static
// ROOT into its child (clip_from_bvh) is for training, not for a file tool.
#pragma once

#include <cmath>
#include <cstdint>
#include <string>

#include "funphase/io/bvh.h"

namespace funphase::data {

// BVH channels hold Euler angles in degrees; the motion module works in radians.
inline constexpr double kDegToRad = M_PI / 180.0;

// Frames [first, last) of `bvh` (last exclusive), 0 <= first < last <= frames;
// every other field unchanged. Throws funphase::Error naming `source` and the
// range otherwise.
io::Bvh cut_bvh(const io::Bvh& bvh, int64_t first, int64_t last, const std::string& source);

// `bvh` sampled at `fps` over the same time span (resample_grid's frames).
// Per joint: three rotation channels that name X, Y and Z once each are
// interpolated by quaternion SLERP in the joint's own Euler order and written
// back in that order, each angle unwrapped to the turn nearest the earlier
// original frame's value; fewer or repeated rotation channels and all position
// channels are interpolated linearly (exact for a single axis). A result frame
// on an original frame time copies that frame's values exactly, so resampling
// to the file's own rate returns every value unchanged. Throws funphase::Error
// naming `source` for a bad rate or a result over kMaxResampledFrames.
io::Bvh resample_bvh(const io::Bvh& bvh, double fps, const std::string& source);

// The file's frame rate: 1 / Frame Time, snapped to the nearest integer when
// within 0.01 % of it (0.0333333 s -> 30 fps), as clip_from_bvh reads it.
double bvh_fps(const io::Bvh& bvh);

}  // namespace funphase::data
