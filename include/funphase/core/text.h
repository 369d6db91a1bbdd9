// Small text helpers shared by the modules.
#pragma once

#include <algorithm>
#include <cctype>
#include <string>

namespace funphase {

// `s` with ASCII letters lowered (file extensions, joint-name matching);
// other bytes, UTF-8 included, unchanged.
inline std::string ascii_lower(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return s;
}

}  // namespace funphase
