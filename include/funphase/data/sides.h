// Which side of the body a joint is on, read from its name: what pairs the
// hips for the facing direction (canonical.h) and every joint with its mirror
// image (mirror.h).
#pragma once

#include <string>

namespace funphase::data {

enum class Side { None, Left, Right };

struct SidedName {
  Side side = Side::None;
  std::string key;  // lower-case name without the side marker: equal for a joint and its mirror image
};

// A side is read from a name containing "left"/"right" (any case, anywhere:
// LeftUpLeg, RightHand), ending in "_L"/"_R" or ".L"/".R" (UpperArm_L),
// starting "L_"/"R_", or holding "_L_"/"_R_" (3ds Max Biped, as in Truebones
// Zoo: Bip01_L_Thigh, key "bip01_thigh"); the first rule that matches
// decides, and within the last "_L_" is looked for before "_R_" (a name
// holding both reads Left, so it and its would-be partner both read Left
// and mirroring refuses them by name). Anything else is on the midline
// (Side::None, key = the lower-case name).
SidedName sided_name(const std::string& joint_name);

}  // namespace funphase::data
