#include "funphase/data/sides.h"

#include <algorithm>
#include <cctype>
#include <utility>

namespace funphase::data {
namespace {

bool ends_with(const std::string& s, const std::string& suffix) {
  return s.size() >= suffix.size() && s.compare(s.size() - suffix.size(), suffix.size(), suffix) == 0;
}

}  // namespace

SidedName sided_name(const std::string& joint_name) {
  std::string n = joint_name;
  std::transform(n.begin(), n.end(), n.begin(), [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  SidedName out;
  out.key = n;
  for (auto [word, side] : {std::pair{"left", Side::Left}, std::pair{"right", Side::Right}}) {
    size_t at = n.find(word);
    if (at != std::string::npos) {
      out.side = side;
      out.key = n.substr(0, at) + n.substr(at + std::string(word).size());
      return out;
    }
  }
  for (auto [marker, side] : {std::pair{"_l", Side::Left}, std::pair{"_r", Side::Right}, std::pair{".l", Side::Left},
                              std::pair{".r", Side::Right}}) {
    if (ends_with(n, marker)) {
      out.side = side;
      out.key = n.substr(0, n.size() - 2);
      return out;
    }
  }
  for (auto [marker, side] : {std::pair{"l_", Side::Left}, std::pair{"r_", Side::Right}}) {
    if (n.rfind(marker, 0) == 0) {
      out.side = side;
      out.key = n.substr(2);
      return out;
    }
  }
  // 3ds Max Biped names, which Truebones Zoo uses (Bip01_L_Thigh,
  // BN_Finger_R_01): the marker between underscores; the key keeps one.
  for (auto [marker, side] : {std::pair{"_l_", Side::Left}, std::pair{"_r_", Side::Right}}) {
    size_t at = n.find(marker);
    if (at != std::string::npos) {
      out.side = side;
      out.key = n.substr(0, at) + n.substr(at + 2);
      return out;
    }
  }
  return out;
}

}  // namespace funphase::data
