#include "funphase/core/preset_path.h"

#include <cstdlib>

#include "funphase/core/error.h"

namespace funphase {
namespace fs = std::filesystem;

bool is_preset_file_path(const std::string& name_or_path) {
  static const std::string suffix = ".json";
  if (name_or_path.find('/') != std::string::npos) return true;
  return name_or_path.size() > suffix.size() &&
         name_or_path.compare(name_or_path.size() - suffix.size(), suffix.size(), suffix) == 0;
}

std::vector<fs::path> preset_search_dirs() {
  std::vector<fs::path> dirs;
  if (const char* env = std::getenv("FUNPHASE_CONFIG_DIR")) dirs.emplace_back(env);
#ifdef FUNPHASE_CONFIG_SOURCE_DIR
  dirs.emplace_back(FUNPHASE_CONFIG_SOURCE_DIR);
#endif
  dirs.emplace_back("configs");
  return dirs;
}

fs::path find_preset_file(const std::string& name_or_path, const PresetLookup& lookup) {
  if (is_preset_file_path(name_or_path)) return fs::path(name_or_path);
  std::vector<std::string> stems;
  if (name_or_path.rfind(lookup.prefix, 0) == 0) {
    stems.push_back(name_or_path);
  } else {
    stems.push_back(lookup.prefix + name_or_path);
    if (lookup.also_unprefixed) stems.push_back(name_or_path);
  }
  const std::vector<fs::path> dirs = preset_search_dirs();
  std::string tried;
  for (const auto& stem : stems) {
    for (const auto& dir : dirs) {
      fs::path candidate = dir / (stem + ".json");
      if (fs::is_regular_file(candidate)) return candidate;
      tried += (tried.empty() ? "" : ", ") + candidate.string();
    }
  }
  const std::string what = lookup.kind.empty() ? "preset" : lookup.kind + " preset";
  throw Error(what + " '" + name_or_path + "' not found (looked for " + tried + ")");
}

}  // namespace funphase
