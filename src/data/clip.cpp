#include "funphase/data/clip.h"

#include <cmath>
#include <string>
#include <vector>

#include <torch/torch.h>

#include "funphase/core/error.h"
#include "funphase/data/bvh_edit.h"
#include "funphase/motion/rotation.h"

namespace funphase::data {
namespace {

// One joint's local transform over all frames, float64.
struct LocalTransforms {
  torch::Tensor rotation;     // [T, 3, 3]
  torch::Tensor translation;  // [T, 3]: OFFSET with translation channels replacing components
};

torch::Tensor axis_rotation(const torch::Tensor& angle, int axis) {
  torch::Tensor c = angle.cos(), s = angle.sin();
  torch::Tensor zero = torch::zeros_like(angle), one = torch::ones_like(angle);
  std::vector<torch::Tensor> m;
  if (axis == 0) m = {one, zero, zero, zero, c, -s, zero, s, c};
  else if (axis == 1) m = {c, zero, s, zero, one, zero, -s, zero, c};
  else m = {c, -s, zero, s, c, zero, zero, zero, one};
  return torch::stack(m, -1).view({angle.size(0), 3, 3});
}

LocalTransforms local_transforms(const io::Bvh& bvh, const torch::Tensor& values, int64_t joint) {
  const io::BvhJoint& j = bvh.joints[joint];
  const int64_t frames = bvh.num_frames;
  const int64_t first = bvh.channel_offset(joint);
  auto f64 = torch::TensorOptions().dtype(torch::kFloat64);

  LocalTransforms out;
  out.translation = torch::tensor({j.offset[0], j.offset[1], j.offset[2]}, f64).expand({frames, 3}).clone();
  std::string order;
  std::vector<int64_t> rotation_columns;
  for (size_t c = 0; c < j.channels.size(); ++c) {
    const io::Channel ch = j.channels[c];
    const int64_t column = first + static_cast<int64_t>(c);
    switch (ch) {
      case io::Channel::Xposition: out.translation.select(1, 0).copy_(values.select(1, column)); break;
      case io::Channel::Yposition: out.translation.select(1, 1).copy_(values.select(1, column)); break;
      case io::Channel::Zposition: out.translation.select(1, 2).copy_(values.select(1, column)); break;
      case io::Channel::Xrotation: order += 'X'; rotation_columns.push_back(column); break;
      case io::Channel::Yrotation: order += 'Y'; rotation_columns.push_back(column); break;
      case io::Channel::Zrotation: order += 'Z'; rotation_columns.push_back(column); break;
    }
  }
  const bool permutation = order.size() == 3 && order.find('X') != std::string::npos &&
                           order.find('Y') != std::string::npos && order.find('Z') != std::string::npos;
  if (permutation) {
    torch::Tensor cols = torch::tensor(rotation_columns, torch::kLong);
    out.rotation = motion::euler_to_matrix(values.index_select(1, cols) * kDegToRad, order);
  } else {
    // Fewer (or repeated) rotation channels: compose them one by one in file order.
    out.rotation = torch::eye(3, f64).expand({frames, 3, 3}).clone();
    for (size_t k = 0; k < order.size(); ++k) {
      torch::Tensor angle = values.select(1, rotation_columns[k]) * kDegToRad;
      out.rotation = torch::matmul(out.rotation, axis_rotation(angle, order[k] - 'X'));
    }
  }
  return out;
}

bool joint_is_static(const io::Bvh& bvh, const torch::Tensor& values, int64_t joint) {
  const int64_t n = static_cast<int64_t>(bvh.joints[joint].channels.size());
  if (n == 0) return true;
  torch::Tensor block = values.narrow(1, bvh.channel_offset(joint), n);
  return (block - block.narrow(0, 0, 1)).abs().max().item<double>() == 0.0;
}

bool has_translation_channels(const io::BvhJoint& joint) {
  for (io::Channel c : joint.channels)
    if (!io::is_rotation(c)) return true;
  return false;
}

}  // namespace

Clip clip_from_bvh(const io::Bvh& bvh, const std::string& name, const std::string& source_name) {
  if (bvh.joints.empty()) throw InputError(source_name, 0, "the file has no joints");
  if (bvh.num_frames <= 0) throw InputError(source_name, 0, "the file has no frames");
  std::vector<int64_t> roots;
  for (size_t j = 0; j < bvh.joints.size(); ++j)
    if (bvh.joints[j].parent < 0) roots.push_back(static_cast<int64_t>(j));
  if (roots.size() != 1 || roots[0] != 0)
    throw InputError(source_name, 0,
                     std::to_string(roots.size()) + " ROOT hierarchies; a clip needs exactly one skeleton");
  const int64_t channels = bvh.num_channels();
  if (static_cast<int64_t>(bvh.values.size()) != bvh.num_frames * channels)
    throw InputError(source_name, 0, "MOTION holds " + std::to_string(bvh.values.size()) + " values, expected " +
                                         std::to_string(bvh.num_frames * channels));

  // A view of the channel table; cloned so the tensor owns its memory.
  torch::Tensor values =
      torch::from_blob(const_cast<double*>(bvh.values.data()), {bvh.num_frames, channels}, torch::kFloat64).clone();

  std::vector<int64_t> root_children;
  for (size_t j = 1; j < bvh.joints.size(); ++j)
    if (bvh.joints[j].parent == 0) root_children.push_back(static_cast<int64_t>(j));
  const io::BvhJoint& root = bvh.joints[0];
  const bool fold = root_children.size() == 1 && root.end_sites.empty() &&
                    (joint_is_static(bvh, values, 0) || has_translation_channels(bvh.joints[root_children[0]]));
  const int64_t first_kept = fold ? root_children[0] : 0;
  // With a single child of the ROOT, that child is joint 1 in depth-first order.
  if (fold && first_kept != 1) throw InputError(source_name, 0, "joints are not in depth-first order");

  motion::Skeleton full = bvh.skeleton();
  const int64_t kept = static_cast<int64_t>(bvh.joints.size()) - first_kept;
  Clip clip;
  clip.name = name;
  clip.source = source_name;
  clip.fps = bvh_fps(bvh);
  for (int64_t j = first_kept; j < static_cast<int64_t>(bvh.joints.size()); ++j) {
    clip.skeleton.names.push_back(full.names[j]);
    clip.skeleton.parents.push_back(j == first_kept ? -1 : full.parents[j] - first_kept);
    clip.skeleton.offsets.push_back(full.offsets[j]);
    clip.skeleton.euler_orders.push_back(full.euler_orders[j]);
    clip.skeleton.end_sites.push_back(full.end_sites[j]);
  }

  std::vector<torch::Tensor> rotations;
  rotations.reserve(kept);
  torch::Tensor root_position;
  for (int64_t j = first_kept; j < static_cast<int64_t>(bvh.joints.size()); ++j) {
    LocalTransforms t = local_transforms(bvh, values, j);
    if (j == first_kept) {
      if (fold) {
        LocalTransforms parent = local_transforms(bvh, values, 0);
        root_position = parent.translation + torch::matmul(parent.rotation, t.translation.unsqueeze(-1)).squeeze(-1);
        t.rotation = torch::matmul(parent.rotation, t.rotation);
      } else {
        root_position = t.translation;
      }
    }
    rotations.push_back(t.rotation);
  }
  clip.rotations = motion::matrix_to_quat(torch::stack(rotations, 1)).to(torch::kFloat32).contiguous();
  clip.root_positions = root_position.to(torch::kFloat32).contiguous();
  return clip;
}

io::Bvh clip_to_bvh(const Clip& clip) {
  validate_clip(clip);
  const int64_t frames = clip.num_frames(), joints = clip.num_joints();
  io::Bvh bvh;
  bvh.frame_time = 1.0 / clip.fps;
  bvh.num_frames = frames;
  std::vector<torch::Tensor> columns;
  torch::Tensor matrices = motion::quat_to_matrix(clip.rotations.to(torch::kFloat64));  // [T, J, 3, 3]
  for (int64_t j = 0; j < joints; ++j) {
    io::BvhJoint joint;
    joint.name = clip.skeleton.names[j];
    joint.parent = clip.skeleton.parents[j];
    joint.offset = clip.skeleton.offsets[j];
    joint.end_sites = clip.skeleton.end_sites[j];
    const std::string& order = clip.skeleton.euler_orders[j];
    if (j == 0) {
      joint.channels = {io::Channel::Xposition, io::Channel::Yposition, io::Channel::Zposition};
      columns.push_back(clip.root_positions.to(torch::kFloat64));
    }
    for (char axis : order)
      joint.channels.push_back(axis == 'X' ? io::Channel::Xrotation
                               : axis == 'Y' ? io::Channel::Yrotation
                                             : io::Channel::Zrotation);
    columns.push_back(motion::matrix_to_euler(matrices.select(1, j), order) / kDegToRad);
    bvh.joints.push_back(std::move(joint));
  }
  torch::Tensor table = torch::cat(columns, 1).contiguous();
  bvh.values.assign(table.data_ptr<double>(), table.data_ptr<double>() + table.numel());
  return bvh;
}

void validate_clip(const Clip& clip) {
  const std::string who = "clip '" + clip.name + "'";
  try {
    clip.skeleton.validate();
  } catch (const Error& e) {
    throw Error(who + ": " + e.what());
  }
  if (!(clip.fps > 0) || !std::isfinite(clip.fps)) throw Error(who + ": fps must be positive");
  const int64_t joints = clip.num_joints();
  if (!clip.rotations.defined() || clip.rotations.dim() != 3 || clip.rotations.size(0) < 1 ||
      clip.rotations.size(1) != joints || clip.rotations.size(2) != 4)
    throw Error(who + ": rotations must be [T, " + std::to_string(joints) + ", 4] with T >= 1");
  if (!clip.root_positions.defined() || clip.root_positions.dim() != 2 ||
      clip.root_positions.size(0) != clip.rotations.size(0) || clip.root_positions.size(1) != 3)
    throw Error(who + ": root_positions must be [" + std::to_string(clip.rotations.size(0)) + ", 3]");
  if (!torch::isfinite(clip.rotations).all().item<bool>() || !torch::isfinite(clip.root_positions).all().item<bool>())
    throw Error(who + ": non-finite values");
}

}  // namespace funphase::data
