// Foot contacts and ground height from global positions (Y up, cm, frames on
// the second-to-last-but-one axis: positions [..., T, J, 3]).
#pragma once

#include <cstdint>
#include <vector>

#include <torch/types.h>

namespace funphase::motion {

struct ContactOptions {
  double height_threshold_cm = 5.0;   // foot within this height above the ground
  double speed_threshold_cm_s = 50.0; // and moving slower than this (horizontal + vertical)
};

// Ground height: the 5th percentile of the foot joints' heights over all
// frames (robust to a few frames of noise). positions [T, J, 3] -> scalar.
double ground_height(const torch::Tensor& positions, const std::vector<int64_t>& feet);

// Contact flags [..., T, F] (bool), F = feet.size(). A foot is in contact on
// frame t when its height above `ground` is below the threshold and its speed
// (central difference; one-sided at the ends) is below the threshold.
torch::Tensor foot_contacts(const torch::Tensor& positions, const std::vector<int64_t>& feet, double fps,
                            double ground, const ContactOptions& options = {});

}  // namespace funphase::motion
