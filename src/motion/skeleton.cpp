#include "funphase/motion/skeleton.h"

#include <algorithm>
#include <cctype>
#include <set>

#include <torch/torch.h>

#include "funphase/core/error.h"
#include "funphase/core/text.h"
#include "funphase/motion/rotation.h"

namespace funphase::motion {

int64_t Skeleton::index_of(const std::string& name) const {
  auto it = std::find(names.begin(), names.end(), name);
  return it == names.end() ? -1 : static_cast<int64_t>(it - names.begin());
}

std::vector<int64_t> Skeleton::children(int64_t joint) const {
  std::vector<int64_t> result;
  for (size_t j = 0; j < parents.size(); ++j) {
    if (parents[j] == joint) result.push_back(static_cast<int64_t>(j));
  }
  return result;
}

torch::Tensor Skeleton::offset_tensor() const { return offset_tensor(torch::kFloat32); }
torch::Tensor Skeleton::adjacency() const { return adjacency(torch::kFloat32); }

torch::Tensor Skeleton::offset_tensor(const torch::TensorOptions& options) const {
  const int64_t count = static_cast<int64_t>(offsets.size());
  // Fill in double first so float64 callers get the exact BVH values.
  torch::Tensor result = torch::empty({count, 3}, torch::kFloat64);
  auto acc = result.accessor<double, 2>();
  for (int64_t j = 0; j < count; ++j) {
    for (int k = 0; k < 3; ++k) acc[j][k] = offsets[static_cast<size_t>(j)][static_cast<size_t>(k)];
  }
  return result.to(options);
}

torch::Tensor Skeleton::adjacency(const torch::TensorOptions& options) const {
  const int64_t count = num_joints();
  torch::Tensor result = torch::zeros({count, count}, torch::kFloat32);
  auto acc = result.accessor<float, 2>();
  for (int64_t j = 0; j < count && j < static_cast<int64_t>(parents.size()); ++j) {
    const int64_t p = parents[static_cast<size_t>(j)];
    if (p < 0 || p >= count) continue;
    acc[j][p] = 1.0f;
    acc[p][j] = 1.0f;
  }
  return result.to(options);
}

void Skeleton::validate() const {
  const size_t count = names.size();
  if (count == 0) throw Error("skeleton: no joints");
  if (parents.size() != count || offsets.size() != count) {
    throw Error("skeleton: " + std::to_string(count) + " names but " + std::to_string(parents.size()) +
                " parents and " + std::to_string(offsets.size()) + " offsets");
  }
  if (!euler_orders.empty() && euler_orders.size() != count) {
    throw Error("skeleton: " + std::to_string(count) + " joints but " + std::to_string(euler_orders.size()) +
                " euler orders");
  }
  if (!end_sites.empty() && end_sites.size() != count) {
    throw Error("skeleton: " + std::to_string(count) + " joints but " + std::to_string(end_sites.size()) +
                " end-site lists");
  }
  std::set<std::string> seen;
  for (size_t j = 0; j < count; ++j) {
    const std::string where = "skeleton joint " + std::to_string(j);
    if (names[j].empty()) throw Error(where + ": empty name");
    if (!seen.insert(names[j]).second) throw Error(where + ": duplicate name '" + names[j] + "'");
    const int64_t p = parents[j];
    if (j == 0 && p != -1) throw Error(where + " '" + names[j] + "': the first joint must be a root (parent -1)");
    if (p < -1 || p >= static_cast<int64_t>(j)) {
      throw Error(where + " '" + names[j] + "': parent " + std::to_string(p) +
                  " is not an earlier joint (joints must be in topological order)");
    }
    if (!euler_orders.empty()) {
      try {
        validate_euler_order(euler_orders[j]);
      } catch (const Error& e) {
        throw Error(where + " '" + names[j] + "': " + e.what());
      }
    }
  }
}

bool Skeleton::same_topology(const Skeleton& other) const {
  return names == other.names && parents == other.parents;
}

const std::vector<std::string>& default_foot_patterns() {
  // "toe" also matches "toes"/"ToeBase"; front feet named Hand (the dog) are
  // deliberately not included: callers pass their own patterns for those.
  static const std::vector<std::string> patterns = {"toe", "toes", "foot", "ankle", "hoof"};
  return patterns;
}

std::vector<int64_t> find_foot_joints(const Skeleton& skeleton, const std::vector<std::string>& patterns) {
  const size_t count = skeleton.names.size();
  std::vector<std::string> lowered_patterns;
  for (const auto& pattern : patterns) {
    if (!pattern.empty()) lowered_patterns.push_back(ascii_lower(pattern));
  }
  std::vector<char> matched(count, 0);
  for (size_t j = 0; j < count; ++j) {
    const std::string name = ascii_lower(skeleton.names[j]);
    for (const auto& pattern : lowered_patterns) {
      if (name.find(pattern) != std::string::npos) {
        matched[j] = 1;
        break;
      }
    }
  }
  // Topological order lets one backward pass mark every joint that has a
  // matched descendant: such a joint is an inner link of a foot chain.
  std::vector<char> has_matched_descendant(count, 0);
  for (size_t j = count; j-- > 0;) {
    const int64_t p = j < skeleton.parents.size() ? skeleton.parents[j] : -1;
    if (p >= 0 && static_cast<size_t>(p) < count && (matched[j] || has_matched_descendant[j])) {
      has_matched_descendant[static_cast<size_t>(p)] = 1;
    }
  }
  std::vector<int64_t> feet;
  for (size_t j = 0; j < count; ++j) {
    if (matched[j] && !has_matched_descendant[j]) feet.push_back(static_cast<int64_t>(j));
  }
  return feet;
}

}  // namespace funphase::motion
