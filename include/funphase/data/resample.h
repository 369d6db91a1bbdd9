// Changing a clip's frame rate and cutting frame ranges.
#pragma once

#include <cstdint>

#include "funphase/data/clip.h"

namespace funphase::data {

// The clip sampled at `fps` (> 0, finite) over the same time span: frame k of
// the result is at time k / fps, for every k with k / fps <= (T - 1) / clip.fps
// (so 30 -> 60 fps turns T frames into 2T - 1). Rotations are interpolated by
// quaternion SLERP (shortest arc), the root position linearly; a result frame
// that falls on an original frame time (within 1e-9 frames) copies that frame
// exactly, so resampling to the clip's own fps returns it unchanged and
// 30 -> 60 -> 30 returns the original. Throws funphase::Error for a bad fps.
Clip resample(const Clip& clip, double fps);

// Frames [first, last) of the clip (last exclusive), 0 <= first < last <= T.
// Throws funphase::Error naming the clip and the range otherwise.
Clip cut(const Clip& clip, int64_t first, int64_t last);

}  // namespace funphase::data
