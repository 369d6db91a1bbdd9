#include "funphase/io/bvh.h"

#include <stdexcept>
#include <string>

namespace funphase::io {

const char* channel_name(Channel c) {
  switch (c) {
    case Channel::Xposition: return "Xposition";
    case Channel::Yposition: return "Yposition";
    case Channel::Zposition: return "Zposition";
    case Channel::Xrotation: return "Xrotation";
    case Channel::Yrotation: return "Yrotation";
    case Channel::Zrotation: return "Zrotation";
  }
  return "?";
}

bool is_rotation(Channel c) {
  return c == Channel::Xrotation || c == Channel::Yrotation || c == Channel::Zrotation;
}

int64_t Bvh::num_channels() const {
  int64_t total = 0;
  for (const BvhJoint& joint : joints) total += static_cast<int64_t>(joint.channels.size());
  return total;
}

int64_t Bvh::channel_offset(int64_t joint) const {
  if (joint < 0 || joint >= static_cast<int64_t>(joints.size()))  // a programming error, not bad input
    throw std::out_of_range("Bvh::channel_offset: joint " + std::to_string(joint) + " out of range [0, " +
                            std::to_string(joints.size()) + ")");
  int64_t offset = 0;
  for (int64_t j = 0; j < joint; ++j) offset += static_cast<int64_t>(joints[j].channels.size());
  return offset;
}

namespace {
// The rotation channels in file order, completed to a permutation of "XYZ":
// an axis without a channel never rotates, so where it goes does not matter.
std::string euler_order_of(const BvhJoint& joint) {
  std::string order;
  for (Channel c : joint.channels) {
    if (c == Channel::Xrotation) order += 'X';
    if (c == Channel::Yrotation) order += 'Y';
    if (c == Channel::Zrotation) order += 'Z';
  }
  if (order.empty()) return "ZXY";
  for (char axis : {'X', 'Y', 'Z'}) {
    if (order.find(axis) == std::string::npos) order += axis;
  }
  return order;
}
}  // namespace

motion::Skeleton Bvh::skeleton() const {
  // Only the aggregate's fields are filled: io does not link funphase_motion.
  motion::Skeleton skeleton;
  skeleton.names.reserve(joints.size());
  for (const BvhJoint& joint : joints) {
    skeleton.names.push_back(joint.name);
    skeleton.parents.push_back(joint.parent);
    skeleton.offsets.push_back(joint.offset);
    skeleton.euler_orders.push_back(euler_order_of(joint));
    skeleton.end_sites.push_back(joint.end_sites);
  }
  return skeleton;
}

}  // namespace funphase::io
