// Ground height and foot contact flags from global joint positions.
#include "funphase/motion/contacts.h"

#include <string>

#include <torch/torch.h>

#include "funphase/core/error.h"

namespace funphase::motion {
namespace {

// positions [..., T, J, 3] -> the feet's positions [..., T, F, 3].
torch::Tensor select_feet(const torch::Tensor& positions, const std::vector<int64_t>& feet, const char* what) {
  if (positions.dim() < 3 || positions.size(-1) != 3) {
    throw Error(std::string(what) + ": positions must be [..., T, J, 3]");
  }
  if (feet.empty()) throw Error(std::string(what) + ": no foot joints given");
  const int64_t joints = positions.size(-2);
  for (int64_t foot : feet) {
    if (foot < 0 || foot >= joints) {
      throw Error(std::string(what) + ": foot joint " + std::to_string(foot) + " is outside 0.." +
                  std::to_string(joints - 1));
    }
  }
  torch::Tensor index = torch::tensor(feet, torch::TensorOptions().dtype(torch::kInt64)).to(positions.device());
  return positions.index_select(-2, index);
}

}  // namespace

double ground_height(const torch::Tensor& positions, const std::vector<int64_t>& feet) {
  torch::Tensor heights = select_feet(positions, feet, "ground_height").select(-1, 1).detach();
  if (heights.numel() == 0) throw Error("ground_height: no frames");
  // quantile needs floating point; double keeps the percentile exact.
  return torch::quantile(heights.reshape({-1}).to(torch::kFloat64), 0.05).item<double>();
}

torch::Tensor foot_contacts(const torch::Tensor& positions, const std::vector<int64_t>& feet, double fps,
                            double ground, const ContactOptions& options) {
  if (!(fps > 0)) throw Error("foot_contacts: fps must be positive, got " + std::to_string(fps));
  torch::Tensor foot = select_feet(positions, feet, "foot_contacts").detach();  // [..., T, F, 3]
  const int64_t frames = foot.size(-3);
  torch::Tensor low = (foot.select(-1, 1) - ground) < options.height_threshold_cm;
  if (frames < 2) return low;  // no velocity from a single frame: height decides
  // Central differences inside, one-sided at the two ends.
  torch::Tensor velocity;
  torch::Tensor first = (foot.narrow(-3, 1, 1) - foot.narrow(-3, 0, 1)) * fps;
  torch::Tensor last = (foot.narrow(-3, frames - 1, 1) - foot.narrow(-3, frames - 2, 1)) * fps;
  if (frames == 2) {
    velocity = torch::cat({first, last}, -3);
  } else {
    torch::Tensor inner = (foot.narrow(-3, 2, frames - 2) - foot.narrow(-3, 0, frames - 2)) * (fps / 2);
    velocity = torch::cat({first, inner, last}, -3);
  }
  torch::Tensor slow = velocity.norm(2, -1) < options.speed_threshold_cm_s;
  return low & slow;
}

}  // namespace funphase::motion
