// Finding a preset file. Every kind of preset (FunPhase, DeepPhase,
// diffusion, controller) lives in configs/<prefix><name>.json and is looked
// up the same way: in $FUNPHASE_CONFIG_DIR, then the source tree's configs/,
// then ./configs. A name that is a path (ends in .json or contains '/') is
// the file itself.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

namespace funphase {

// How one kind of preset is named.
struct PresetLookup {
  // Names the kind in the not-found error, "<kind> preset '<name>' not
  // found (...)"; empty gives "preset '<name>' not found (...)".
  std::string kind;
  // Put before a bare name that does not already start with it: with
  // "diffusion_", "tiny" is looked for as diffusion_tiny.json and
  // "diffusion_tiny" as itself. Empty: the name as given.
  std::string prefix;
  // After the prefixed name has been looked for in every folder, also look
  // for the name as given (DeepPhase: a FunPhase preset named by mistake is
  // found, and its loader says it is the wrong kind rather than missing).
  bool also_unprefixed = false;
};

// True where `name_or_path` names a file rather than a preset: it contains
// '/' or ends in ".json" (and is more than ".json").
bool is_preset_file_path(const std::string& name_or_path);

// The folders presets are looked for in, in order: $FUNPHASE_CONFIG_DIR
// (where set), the source tree's configs/ (where the build knows it), then
// ./configs.
std::vector<std::filesystem::path> preset_search_dirs();

// The file `name_or_path` stands for. A path (see is_preset_file_path) is
// returned as given, unchecked: reading it reports a missing file. A name is
// the first <folder>/<name>.json, over preset_search_dirs() and the names
// `lookup` makes of it, that is a regular file. Throws funphase::Error
// "<kind> preset '<name>' not found (looked for <every file tried, ", "-separated>)".
std::filesystem::path find_preset_file(const std::string& name_or_path, const PresetLookup& lookup = {});

}  // namespace funphase
