#include "funphase/data/bvh_edit.h"

#include <cmath>
#include <string>
#include <vector>

#include <torch/torch.h>

#include "funphase/core/error.h"
#include "funphase/data/resample.h"
#include "funphase/motion/rotation.h"

namespace funphase::data {
namespace {

// The columns of one joint's rotation channels, and their axes in file order.
struct RotationChannels {
  std::vector<int64_t> columns;
  std::string order;
  // Three channels naming X, Y and Z once each: one Euler rotation, SLERPed.
  bool is_euler() const {
    return order.size() == 3 && order.find('X') != std::string::npos && order.find('Y') != std::string::npos &&
           order.find('Z') != std::string::npos;
  }
};

RotationChannels rotation_channels(const io::Bvh& bvh, int64_t joint) {
  RotationChannels out;
  const auto& channels = bvh.joints[joint].channels;
  const int64_t first = bvh.channel_offset(joint);
  for (size_t c = 0; c < channels.size(); ++c) {
    if (!io::is_rotation(channels[c])) continue;
    out.columns.push_back(first + static_cast<int64_t>(c));
    out.order += static_cast<char>('X' + (static_cast<int>(channels[c]) - static_cast<int>(io::Channel::Xrotation)));
  }
  return out;
}

// SLERP of one joint's Euler channels [T_out, 3] (degrees) between the frames
// of `grid`, each angle moved by whole turns to lie nearest `reference`
// (the earlier original frame's angle), so the curves do not jump by 360.
torch::Tensor slerp_euler(const torch::Tensor& degrees, const std::string& order, const torch::Tensor& lo,
                          const torch::Tensor& hi, const torch::Tensor& w) {
  torch::Tensor q = motion::matrix_to_quat(motion::euler_to_matrix(degrees * kDegToRad, order));
  torch::Tensor blended = motion::quat_slerp(q.index_select(0, lo), q.index_select(0, hi), w.unsqueeze(-1));
  torch::Tensor angles = motion::matrix_to_euler(motion::quat_to_matrix(blended), order) / kDegToRad;
  torch::Tensor reference = degrees.index_select(0, lo);
  return angles + 360.0 * torch::round((reference - angles) / 360.0);
}

}  // namespace

double bvh_fps(const io::Bvh& bvh) {
  double fps = 1.0 / bvh.frame_time;
  // Files round Frame Time to 6-7 digits (0.0333333): snap so 30 fps data is exactly 30.
  if (std::abs(fps - std::round(fps)) < 1e-4 * fps) fps = std::round(fps);
  return fps;
}

io::Bvh cut_bvh(const io::Bvh& bvh, int64_t first, int64_t last, const std::string& source) {
  if (first < 0 || last > bvh.num_frames || first >= last)
    throw Error(source + ": frame range [" + std::to_string(first) + ", " + std::to_string(last) +
                ") is not inside its " + std::to_string(bvh.num_frames) + " frames (need 0 <= first < last <= " +
                std::to_string(bvh.num_frames) + ")");
  io::Bvh out = bvh;
  const int64_t channels = bvh.num_channels();
  out.num_frames = last - first;
  out.values.assign(bvh.values.begin() + first * channels, bvh.values.begin() + last * channels);
  return out;
}

io::Bvh resample_bvh(const io::Bvh& bvh, double fps, const std::string& source) {
  const ResampleGrid grid = resample_grid(bvh.num_frames, static_cast<int64_t>(bvh.joints.size()), bvh_fps(bvh), fps, source);
  const int64_t count = grid.size(), channels = bvh.num_channels();
  io::Bvh out = bvh;
  out.frame_time = 1.0 / fps;
  out.num_frames = count;
  out.values.assign(count * channels, 0.0);
  if (channels == 0) return out;

  auto f64 = torch::TensorOptions().dtype(torch::kFloat64);
  torch::Tensor values =
      torch::from_blob(const_cast<double*>(bvh.values.data()), {bvh.num_frames, channels}, f64);
  torch::Tensor lo = torch::tensor(grid.lower, torch::kLong), hi = torch::tensor(grid.upper, torch::kLong);
  torch::Tensor w = torch::tensor(grid.weight, f64);
  // Linear for every channel first; Euler triples are then replaced by SLERP.
  torch::Tensor v0 = values.index_select(0, lo), v1 = values.index_select(0, hi);
  torch::Tensor result = v0 + (v1 - v0) * w.unsqueeze(1);
  for (int64_t j = 0; j < static_cast<int64_t>(bvh.joints.size()); ++j) {
    const RotationChannels rot = rotation_channels(bvh, j);
    if (!rot.is_euler()) continue;
    torch::Tensor cols = torch::tensor(rot.columns, torch::kLong);
    result.index_copy_(1, cols, slerp_euler(values.index_select(1, cols), rot.order, lo, hi, w));
  }
  // Exact copies where a result frame falls on an original one.
  result = torch::where((w == 0).unsqueeze(1), v0, result).contiguous();
  std::copy(result.data_ptr<double>(), result.data_ptr<double>() + count * channels, out.values.begin());
  return out;
}

}  // namespace funphase::data
