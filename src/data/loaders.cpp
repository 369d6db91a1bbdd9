#include "funphase/data/loaders.h"

#include <algorithm>
#include <cctype>
#include <fstream>
#include <map>
#include <mutex>
#include <optional>
#include <regex>
#include <set>
#include <sstream>

#include <nlohmann/json.hpp>

#include "funphase/core/atomic_file.h"
#include "funphase/core/error.h"
#include "funphase/core/text.h"
#include "funphase/data/synthetic.h"
#include "funphase/io/bvh.h"

namespace fs = std::filesystem;

namespace funphase::data {
namespace {

// The nearest file `name` relative to the BVH's folder or up to two levels
// above, as datasets keep their metadata beside or above the data folder.
std::optional<fs::path> find_upward(const fs::path& bvh_file, const fs::path& name) {
  fs::path dir = bvh_file.parent_path();
  for (int level = 0; level < 3; ++level) {
    fs::path candidate = dir / name;
    std::error_code ec;
    if (fs::is_regular_file(candidate, ec)) return candidate;
    if (!dir.has_parent_path() || dir.parent_path() == dir) break;
    dir = dir.parent_path();
  }
  return std::nullopt;
}

// Non-empty lines with CR and surrounding blanks removed.
std::vector<std::string> read_lines(const fs::path& file) {
  std::istringstream in(read_file(file));
  std::vector<std::string> lines;
  std::string line;
  while (std::getline(in, line)) {
    size_t b = line.find_first_not_of(" \t\r");
    size_t e = line.find_last_not_of(" \t\r");
    if (b != std::string::npos) lines.push_back(line.substr(b, e - b + 1));
  }
  return lines;
}

// Label files are read once per folder, not once per clip.
const std::vector<std::string>& cached_lines(const fs::path& file) {
  static std::map<std::string, std::vector<std::string>> cache;
  static std::mutex mutex;
  std::lock_guard<std::mutex> lock(mutex);
  auto key = fs::absolute(file).lexically_normal().string();
  auto it = cache.find(key);
  if (it == cache.end()) it = cache.emplace(key, read_lines(file)).first;
  return it->second;
}

void add_bandai_labels(Clip& clip, const fs::path& bvh_file) {
  fs::path json_file = bvh_file;
  json_file.replace_extension(".json");
  if (!fs::is_regular_file(json_file))
    throw InputError(bvh_file.string(), 0, "Bandai Namco label file " + json_file.filename().string() + " is missing");
  auto content_file = find_upward(bvh_file, fs::path("cfg") / "content_label.txt");
  auto style_file = find_upward(bvh_file, fs::path("cfg") / "style_label.txt");
  if (!content_file || !style_file)
    throw InputError(bvh_file.string(), 0, "no cfg/content_label.txt and cfg/style_label.txt beside or above it");
  nlohmann::json labels;
  try {
    labels = nlohmann::json::parse(read_file(json_file));
  } catch (const nlohmann::json::exception& e) {
    throw InputError(json_file.string(), 0, std::string("not valid JSON: ") + e.what());
  }
  auto pick = [&](const char* kind, const fs::path& names_file) {
    if (!labels.is_object() || !labels.contains(kind) || !labels[kind].is_number_integer())
      throw InputError(json_file.string(), 0, std::string("expected an integer \"") + kind + "\"");
    const auto& names = cached_lines(names_file);
    int64_t index = labels[kind].get<int64_t>();
    if (index < 0 || index >= static_cast<int64_t>(names.size()))
      throw InputError(json_file.string(), 0,
                       std::string(kind) + " index " + std::to_string(index) + " outside 0.." +
                           std::to_string(names.size() - 1) + " of " + names_file.string());
    // cfg lists spell labels with their subset prefix ("dataset-1_walk").
    std::string name = names[index];
    for (const char* prefix : {"dataset-1_", "dataset-2_"})
      if (name.rfind(prefix, 0) == 0) name = name.substr(std::string(prefix).size());
    clip.labels[kind] = name;
  };
  pick("content", *content_file);
  pick("style", *style_file);
}

void add_style100_label(Clip& clip, const fs::path& bvh_file) {
  std::string stem = bvh_file.stem().string();
  std::string token = stem.substr(0, stem.find('_'));
  if (auto names_file = find_upward(bvh_file, "style_names.txt")) {
    for (const auto& name : cached_lines(*names_file))
      if (ascii_lower(name) == ascii_lower(token)) {
        clip.labels["style"] = name;
        return;
      }
    throw InputError(bvh_file.string(), 0, "style '" + token + "' is not listed in " + names_file->string());
  }
  clip.labels["style"] = token;
}

void add_dog_split(Clip& clip, const fs::path& bvh_file) {
  const std::string stem = bvh_file.stem().string();
  for (const char* split : {"train", "test"}) {
    auto list = find_upward(bvh_file, std::string("pan_split_") + split + ".txt");
    if (!list) continue;
    const auto& names = cached_lines(*list);
    if (std::find(names.begin(), names.end(), stem) != names.end()) clip.predefined_split = split;
  }
}

void add_generic_label(Clip& clip, const fs::path& bvh_file, const fs::path& root, const LoadOptions& options) {
  if (options.label_pattern.empty()) return;
  std::regex pattern;
  try {
    pattern = std::regex(options.label_pattern);
  } catch (const std::regex_error& e) {
    throw Error("bad --label-pattern '" + options.label_pattern + "': " + e.what());
  }
  if (pattern.mark_count() != 1)
    throw Error("--label-pattern '" + options.label_pattern + "' must have exactly one capture group, it has " +
                std::to_string(pattern.mark_count()));
  std::string relative = fs::is_directory(root) ? bvh_file.lexically_relative(root).generic_string()
                                                : bvh_file.filename().generic_string();
  std::smatch match;
  if (std::regex_search(relative, match, pattern) && match[1].matched) clip.labels[options.label_kind] = match[1];
}

}  // namespace

const char* format_name(DatasetFormat format) {
  switch (format) {
    case DatasetFormat::Auto: return "auto";
    case DatasetFormat::BandaiNamco: return "bandai";
    case DatasetFormat::Style100: return "100style";
    case DatasetFormat::MannDog: return "dog";
    case DatasetFormat::Generic: return "generic";
    case DatasetFormat::Synthetic: return "synthetic";
  }
  return "?";
}

DatasetFormat parse_format(const std::string& name) {
  const std::string n = ascii_lower(name);
  for (DatasetFormat f : {DatasetFormat::Auto, DatasetFormat::BandaiNamco, DatasetFormat::Style100,
                          DatasetFormat::MannDog, DatasetFormat::Generic, DatasetFormat::Synthetic})
    if (n == format_name(f)) return f;
  if (n == "bandai_namco") return DatasetFormat::BandaiNamco;
  if (n == "mann_dog") return DatasetFormat::MannDog;
  throw Error("unknown dataset format '" + name + "' (expected auto, bandai, 100style, dog, generic or synthetic)");
}

DatasetFormat detect_format(const fs::path& bvh_file) {
  if (bvh_file == "synthetic") return DatasetFormat::Synthetic;
  // Nearest marker wins, so a dataset nested in another keeps its own format.
  fs::path dir = bvh_file.parent_path();
  for (int level = 0; level < 3; ++level) {
    std::error_code ec;
    if (fs::is_regular_file(dir / "cfg" / "content_label.txt", ec)) return DatasetFormat::BandaiNamco;
    if (fs::is_regular_file(dir / "style_names.txt", ec)) return DatasetFormat::Style100;
    if (fs::is_regular_file(dir / "pan_split_train.txt", ec)) return DatasetFormat::MannDog;
    if (!dir.has_parent_path() || dir.parent_path() == dir) break;
    dir = dir.parent_path();
  }
  return DatasetFormat::Generic;
}

std::vector<fs::path> list_files_once(const fs::path& folder, const std::function<bool(const fs::path&)>& keep) {
  std::vector<fs::path> files;
  // Symlinked folders are followed (datasets are often linked in), but each
  // real folder once: a link back up (a loop) or a second link to the same
  // folder would otherwise fail the walk or list its files twice.
  try {
    std::set<fs::path> seen_dirs{fs::canonical(folder)};
    for (fs::recursive_directory_iterator it(folder, fs::directory_options::follow_directory_symlink), end; it != end;
         ++it) {
      if (it->is_directory() && !seen_dirs.insert(fs::canonical(it->path())).second) {
        it.disable_recursion_pending();
        continue;
      }
      if (it->is_regular_file() && keep(it->path())) files.push_back(it->path());
    }
    std::sort(files.begin(), files.end(), [&](const fs::path& a, const fs::path& b) {
      return a.lexically_relative(folder).generic_string() < b.lexically_relative(folder).generic_string();
    });
    // A file reached twice (a symlinked copy) is one file: the first path wins.
    std::set<fs::path> seen_files;
    files.erase(std::remove_if(files.begin(), files.end(),
                               [&](const fs::path& f) { return !seen_files.insert(fs::canonical(f)).second; }),
                files.end());
  } catch (const fs::filesystem_error& e) {
    throw Error(folder.string() + ": cannot list the folder: " + e.what());
  }
  return files;
}

std::vector<fs::path> list_bvh_files(const fs::path& path) {
  std::error_code ec;
  if (!fs::exists(path, ec)) throw Error(path.string() + ": no such file or folder");
  if (!fs::is_directory(path)) return {path};
  auto files = list_files_once(path, [](const fs::path& p) { return ascii_lower(p.extension().string()) == ".bvh"; });
  if (files.empty()) throw Error(path.string() + ": no .bvh files in this folder");
  return files;
}

Clip load_clip_file(const fs::path& file, const fs::path& root, DatasetFormat format, const LoadOptions& options) {
  io::Bvh bvh = io::read_bvh(file);
  Clip clip = clip_from_bvh(bvh, file.stem().string(), file.string());
  switch (format) {
    case DatasetFormat::BandaiNamco: add_bandai_labels(clip, file); break;
    case DatasetFormat::Style100: add_style100_label(clip, file); break;
    case DatasetFormat::MannDog: add_dog_split(clip, file); break;
    case DatasetFormat::Generic: add_generic_label(clip, file, root, options); break;
    case DatasetFormat::Auto:
    case DatasetFormat::Synthetic:
      throw Error(file.string() + ": load_clip_file needs a concrete on-disk format");
  }
  return clip;
}

std::vector<Clip> load_clips(const fs::path& path, const LoadOptions& options) {
  if (path == "synthetic" || options.format == DatasetFormat::Synthetic) {
    if (path != "synthetic") throw Error("format 'synthetic' takes the path \"synthetic\", not " + path.string());
    return synthetic_dataset();
  }
  std::vector<Clip> clips;
  for (const fs::path& file : list_bvh_files(path)) {
    DatasetFormat format = options.format == DatasetFormat::Auto ? detect_format(file) : options.format;
    clips.push_back(load_clip_file(file, path, format, options));
  }
  // Stems name clips; where two folders hold the same stem, use relative paths.
  std::map<std::string, int> count;
  for (const auto& c : clips) ++count[c.name];
  if (fs::is_directory(path))
    for (auto& c : clips)
      if (count[c.name] > 1) {
        fs::path rel = fs::path(c.source).lexically_relative(path);
        c.name = rel.replace_extension().generic_string();
      }
  return clips;
}

}  // namespace funphase::data
