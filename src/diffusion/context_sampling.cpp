#include "funphase/diffusion/context_sampling.h"

#include <algorithm>
#include <cmath>
#include <vector>

#include "funphase/train/training_loop.h"

namespace funphase::diffusion {

const char* context_kind_name(ContextKind k) {
  switch (k) {
    case ContextKind::Prefix: return "prefix";
    case ContextKind::Keyframes: return "keyframes";
    case ContextKind::Joints: return "joints";
  }
  return "";
}

ContextKind reduce_to_context(nn::MotionInput& input, std::mt19937_64& rng, int64_t W, int64_t min_joints,
                              torch::Device device) {
  const auto kind = static_cast<ContextKind>(std::uniform_int_distribution<int>(0, 2)(rng));
  if (kind == ContextKind::Prefix) {
    const int64_t L = std::uniform_int_distribution<int64_t>(std::min<int64_t>(std::max<int64_t>(2, W / 4), W - 1),
                                                             std::max<int64_t>(1, W - 1))(rng);
    input.rot6d = input.rot6d.slice(1, 0, L);
    input.root = input.root.slice(1, 0, L);
    input.times = input.times.slice(1, 0, L);
  } else if (kind == ContextKind::Keyframes) {
    const int64_t every = std::uniform_int_distribution<int64_t>(2, std::max<int64_t>(2, W / 3))(rng);
    const int64_t phase = std::uniform_int_distribution<int64_t>(0, every - 1)(rng);
    std::vector<int64_t> keep;
    for (int64_t k = 0; k < W; ++k) {
      if ((k + phase) % every == 0 || k == W - 1) keep.push_back(k);
    }
    auto idx = torch::tensor(keep, torch::kInt64).to(device);
    input.rot6d = input.rot6d.index_select(1, idx);
    input.root = input.root.index_select(1, idx);
    input.times = input.times.index_select(1, idx);
  } else {
    const double share = 0.2 + 0.6 * std::uniform_real_distribution<double>(0.0, 1.0)(rng);
    const int64_t kept = std::clamp<int64_t>(std::llround(share * static_cast<double>(min_joints)), 1, min_joints);
    auto idx = train::sample_sorted(rng, min_joints, kept).to(device);
    input.rot6d = input.rot6d.index_select(2, idx);
    input.joint_codes = input.joint_codes.index_select(1, idx);
    input.joint_mask = input.joint_mask.index_select(1, idx);
  }
  return kind;
}

}  // namespace funphase::diffusion
