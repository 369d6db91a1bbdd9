// Test-only reader of a BVH HIERARCHY block: joint names, parents, offsets
// and rotation channel orders, enough to check the motion module against the
// real skeletons in shared data without depending on the io module.
#pragma once

#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "funphase/motion/skeleton.h"

namespace funphase::testing {

inline motion::Skeleton scan_bvh_hierarchy(const std::filesystem::path& path) {
  std::ifstream in(path);
  motion::Skeleton skeleton;
  std::vector<int64_t> stack;  // open joints; -2 marks an End Site block
  std::string token;
  int64_t pending = -1;        // joint named but its '{' not yet read
  bool pending_end_site = false;
  while (in >> token) {
    if (token == "MOTION") break;
    if (token == "ROOT" || token == "JOINT") {
      std::string name;
      in >> name;
      int64_t parent = -1;
      for (auto it = stack.rbegin(); it != stack.rend(); ++it) {
        if (*it >= 0) {
          parent = *it;
          break;
        }
      }
      skeleton.names.push_back(name);
      skeleton.parents.push_back(parent);
      skeleton.offsets.push_back({0, 0, 0});
      skeleton.euler_orders.push_back("XYZ");
      skeleton.end_sites.emplace_back();
      pending = skeleton.num_joints() - 1;
    } else if (token == "End") {
      in >> token;  // "Site"
      pending_end_site = true;
    } else if (token == "{") {
      stack.push_back(pending_end_site ? -2 : pending);
      pending_end_site = false;
    } else if (token == "}") {
      stack.pop_back();
    } else if (token == "OFFSET") {
      motion::Vec3 v{};
      in >> v[0] >> v[1] >> v[2];
      if (!stack.empty() && stack.back() >= 0) {
        skeleton.offsets[static_cast<size_t>(stack.back())] = v;
      } else if (!stack.empty()) {
        int64_t owner = stack.size() >= 2 ? stack[stack.size() - 2] : -1;
        if (owner >= 0) skeleton.end_sites[static_cast<size_t>(owner)].push_back(v);
      }
    } else if (token == "CHANNELS") {
      int count = 0;
      in >> count;
      std::string order;
      for (int c = 0; c < count; ++c) {
        std::string channel;
        in >> channel;
        if (channel.find("rotation") != std::string::npos) order += channel[0];
      }
      if (!stack.empty() && stack.back() >= 0) skeleton.euler_orders[static_cast<size_t>(stack.back())] = order;
    }
  }
  return skeleton;
}

// The first .bvh file (sorted by name) under `folder`, or empty.
inline std::filesystem::path first_bvh(const std::filesystem::path& folder) {
  std::vector<std::filesystem::path> files;
  if (!std::filesystem::exists(folder)) return {};
  for (const auto& entry : std::filesystem::recursive_directory_iterator(folder)) {
    if (entry.path().extension() == ".bvh") files.push_back(entry.path());
  }
  std::sort(files.begin(), files.end());
  return files.empty() ? std::filesystem::path() : files.front();
}

}  // namespace funphase::testing
