// Pieces the evaluation tables share (evaluation.cpp, superres.cpp,
// inbetween_table.cpp); private
// to the eval module.
#pragma once

#include <cstddef>
#include <limits>
#include <string>
#include <vector>

#include "funphase/data/clip.h"
#include "funphase/eval/evaluation.h"
#include "funphase/eval/methods.h"

namespace funphase::eval::detail {

// The value of a metric that is not defined (shown as "n/a").
inline constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// The first `frames` frames of a clip.
data::Clip first_frames(const data::Clip& clip, int64_t frames);
// The row label of methods[m]: its label(), with the run folder's name added
// when another method of the table has the same label (two FunPhase-32C runs).
std::string row_label(const std::vector<Method*>& methods, size_t m);
// "30 fps", "29.97 fps"; "each clip's own rate" for 0.
std::string fps_text(double fps);
// "60 fps" / "60, 120 fps" for a list of clip rates.
std::string rates_text(const std::vector<double>& rates);
// `v` with `decimals` decimals; "n/a" when not finite.
std::string format_value(double v, int decimals);

// The super-resolution table: every selected clip whose own rate is an
// integer multiple m >= 2 of the runs' `rate`, reconstructed by every method
// at that own rate; position error on the frames of the runs' grid (index %
// m == 0) and between them, ACL at the clip's rate.
SuperResResults superres_table(const std::vector<Method*>& methods, const std::vector<data::Clip>& clips,
                               const std::vector<int64_t>& selected, double rate,
                               const std::vector<std::string>& patterns, const MetricOptions& metric_options,
                               const ProgressFn& progress);

// Table 7: every method with a FunPhase model (FunPhase and Function AE runs)
// in-betweens non-overlapping windows of `refs` (all scored, whatever split
// they came from) at each of options.keyframe_distances, free and with its
// keyframes enforced, beside one SLERP row per frame rate; rows go to
// out.inbetween (SLERP, Function AE, FunPhase), a reason for a missing row
// to out.inbetween_note.
void inbetween_table(const std::vector<Method*>& methods, const std::vector<data::Clip>& refs,
                     const EvalOptions& options, const ProgressFn& progress, EvalResults& out);

}  // namespace funphase::eval::detail
