// Helpers shared by the data tests: an independent scalar forward kinematics
// straight from BVH channels, small hand-built clips, and file paths.
#pragma once

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <filesystem>
#include <string>
#include <vector>

#include <torch/torch.h>

#include "funphase/data/clip.h"
#include "funphase/data/dataset.h"
#include "funphase/io/bvh.h"
#include "support/test_support.h"

namespace funphase::testing {

using Mat3 = std::array<std::array<double, 3>, 3>;

inline Mat3 mat_mul(const Mat3& a, const Mat3& b) {
  Mat3 c{};
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j)
      for (int k = 0; k < 3; ++k) c[i][j] += a[i][k] * b[k][j];
  return c;
}

inline Mat3 axis_matrix(int axis, double degrees) {
  const double r = degrees * M_PI / 180.0, c = std::cos(r), s = std::sin(r);
  if (axis == 0) return {{{1, 0, 0}, {0, c, -s}, {0, s, c}}};
  if (axis == 1) return {{{c, 0, s}, {0, 1, 0}, {-s, 0, c}}};
  return {{{c, -s, 0}, {s, c, 0}, {0, 0, 1}}};
}

// Global joint positions [frames][joints] of a BVH, computed from its
// channels alone: translation channels replace OFFSET components (every
// joint, as Blender reads them), rotations compose in channel order.
inline std::vector<std::vector<std::array<double, 3>>> bvh_global_positions(const io::Bvh& bvh) {
  const size_t joints = bvh.joints.size();
  std::vector<std::vector<std::array<double, 3>>> out(bvh.num_frames, std::vector<std::array<double, 3>>(joints));
  std::vector<Mat3> global(joints);
  for (int64_t f = 0; f < bvh.num_frames; ++f) {
    for (size_t j = 0; j < joints; ++j) {
      const io::BvhJoint& joint = bvh.joints[j];
      std::array<double, 3> t = joint.offset;
      Mat3 r{{{1, 0, 0}, {0, 1, 0}, {0, 0, 1}}};
      const int64_t first = bvh.channel_offset(static_cast<int64_t>(j));
      for (size_t c = 0; c < joint.channels.size(); ++c) {
        const double v = bvh.value(f, first + static_cast<int64_t>(c));
        const int kind = static_cast<int>(joint.channels[c]);
        if (kind < 3) t[kind] = v;
        else r = mat_mul(r, axis_matrix(kind - 3, v));
      }
      if (joint.parent < 0) {
        out[f][j] = t;
        global[j] = r;
      } else {
        const Mat3& g = global[joint.parent];
        for (int a = 0; a < 3; ++a)
          out[f][j][a] = out[f][joint.parent][a] + g[a][0] * t[0] + g[a][1] * t[1] + g[a][2] * t[2];
        global[j] = mat_mul(g, r);
      }
    }
  }
  return out;
}

// A small real file of each dataset, relative to shared_data().
inline std::filesystem::path bandai1_file(const std::string& stem = "dataset-1_walk_normal_002") {
  return shared_data() / "bandai_namco" / "dataset-1" / "data" / (stem + ".bvh");
}
inline std::filesystem::path bandai2_file(const std::string& stem = "dataset-2_walk_masculine_008") {
  return shared_data() / "bandai_namco" / "dataset-2" / "data" / (stem + ".bvh");
}
inline std::filesystem::path dog_file(const std::string& stem = "D1_010_KAN01_002") {
  return shared_data() / "mann_dog" / "bvh" / (stem + ".bvh");
}
inline std::filesystem::path style100_file(const std::string& stem = "rushed_reference") {
  return shared_data() / "100style_sample" / "bvh" / (stem + ".bvh");
}
inline std::filesystem::path chicken_file(const std::string& stem = "Chicken_Walk") {
  return shared_data() / "truebones_chicken" / (stem + ".bvh");
}

// Largest distance (cm), over a dataset's training windows of its first
// skeleton, between a mirrored window's joints and the original window's
// partners reflected across x = 0 (mirror.h): 0 for an exactly symmetric rig.
inline double largest_mirror_miss_cm(const data::MotionDataset& dataset) {
  const auto partner = torch::tensor(dataset.mirror_map(0).partner, torch::kInt64);
  double worst = 0;
  for (const auto& ref : dataset.windows(data::Split::Train)) {
    data::WindowRef mirrored = ref;
    mirrored.mirrored = true;
    const auto expected = dataset.window(ref).positions.index_select(1, partner) * torch::tensor({-1.0f, 1.0f, 1.0f});
    worst = std::max(worst, (dataset.window(mirrored).positions - expected).abs().max().item<double>());
  }
  return worst;
}

// A chain skeleton of `joints` joints: Hips at the root, then LeftUpLeg /
// RightUpLeg beside it (left at +X) and a spine chain; euler orders ZXY.
inline motion::Skeleton test_skeleton(int64_t joints) {
  motion::Skeleton s;
  for (int64_t j = 0; j < joints; ++j) {
    std::string name = j == 0 ? "Hips" : j == 1 ? "LeftUpLeg" : j == 2 ? "RightUpLeg" : "Spine" + std::to_string(j);
    s.names.push_back(name);
    s.parents.push_back(j == 0 ? -1 : j <= 3 ? 0 : j - 1);
    s.offsets.push_back(j == 0 ? motion::Vec3{0, 90, 0} : j == 1 ? motion::Vec3{10, -5, 0}
                        : j == 2 ? motion::Vec3{-10, -5, 0} : motion::Vec3{0, 12, 1});
    s.euler_orders.push_back("ZXY");
    s.end_sites.push_back({});
  }
  return s;
}

// A clip on test_skeleton(joints): the root turned by `yaw` radians about +Y
// and walking `speed` cm per frame along the direction it faces, small
// wiggles on the other joints.
inline data::Clip walking_clip(const std::string& name, int64_t frames, int64_t joints, double yaw, double speed,
                               double fps = 30.0) {
  data::Clip clip;
  clip.name = name;
  clip.skeleton = test_skeleton(joints);
  clip.fps = fps;
  torch::Tensor t = torch::arange(frames, torch::kFloat64);
  torch::Tensor q = torch::zeros({frames, joints, 4}, torch::kFloat64);
  q.select(2, 0).fill_(1.0);
  // Root yaw quaternion (cos(yaw/2), 0, sin(yaw/2), 0).
  q.select(1, 0).select(1, 0).fill_(std::cos(yaw / 2));
  q.select(1, 0).select(1, 2).fill_(std::sin(yaw / 2));
  for (int64_t j = 1; j < joints; ++j) {
    torch::Tensor angle = 0.2 * torch::sin(t * 0.3 + j);
    q.select(1, j).select(1, 0).copy_((angle / 2).cos());
    q.select(1, j).select(1, 1).copy_((angle / 2).sin());
  }
  clip.rotations = q.to(torch::kFloat32);
  torch::Tensor root = torch::zeros({frames, 3}, torch::kFloat64);
  root.select(1, 0).copy_(5.0 + speed * t * std::sin(yaw));
  root.select(1, 1).fill_(90.0);
  root.select(1, 2).copy_(-3.0 + speed * t * std::cos(yaw));
  clip.root_positions = root.to(torch::kFloat32);
  return clip;
}

}  // namespace funphase::testing
