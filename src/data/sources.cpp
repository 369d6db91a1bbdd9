#include "funphase/data/sources.h"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <map>
#include <set>

#include <nlohmann/json.hpp>

#include "funphase/core/error.h"
#include "funphase/core/json_reader.h"
#include "funphase/data/loaders.h"

namespace funphase::data {
namespace fs = std::filesystem;
using nlohmann::json;

namespace {

bool is_manifest(const std::string& argument) {
  const fs::path p(argument);
  std::string ext = p.extension().string();
  for (auto& c : ext) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return ext == ".json";
}

DataSource source_from_json(const json& j, const std::string& where) {
  DataSource s;
  JsonObjectReader r(j, where);
  r.required("path", s.path);
  r.optional("format", s.format);
  r.optional("label_pattern", s.label_pattern);
  r.optional("name", s.name);
  r.optional("weight", s.weight);
  r.finish(" (a source has path, format, label_pattern, name and weight)");
  return s;
}

}  // namespace

std::string default_source_name(const std::string& path) {
  if (path == "synthetic") return path;
  fs::path p = fs::path(path).lexically_normal();
  if (p.filename().empty()) p = p.parent_path();  // "folder/" -> "folder"
  std::string name = p.filename().string();
  std::string lower = name;
  for (auto& c : lower) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  if (lower.size() > 4 && lower.substr(lower.size() - 4) == ".bvh") name.resize(name.size() - 4);
  if (name.empty() || name == "." || name == "..") name = fs::absolute(p).lexically_normal().filename().string();
  return name;
}

std::vector<DataSource> resolve_sources(std::vector<DataSource> sources) {
  if (sources.empty()) throw Error("--data is required (a folder of BVH files, 'synthetic', or a manifest .json)");
  std::map<std::string, std::string> seen;  // name -> path
  for (auto& s : sources) {
    if (s.path.empty()) throw Error("a data source has an empty path");
    parse_format(s.format);  // throws listing the valid names
    if (!std::isfinite(s.weight) || s.weight <= 0)
      throw Error("data source " + s.path + ": weight must be finite and > 0, got " + std::to_string(s.weight));
    if (s.name.empty()) s.name = default_source_name(s.path);
    auto [it, fresh] = seen.emplace(s.name, s.path);
    if (!fresh)
      throw Error("data sources " + it->second + " and " + s.path + " are both named '" + s.name +
                  "'; give them names in a manifest (\"name\": ...)");
  }
  return sources;
}

std::vector<DataSource> read_source_manifest(const fs::path& file) {
  std::ifstream in(file);
  if (!in) throw InputError(file.string(), 0, "cannot open the data manifest");
  json j;
  try {
    j = json::parse(in);
  } catch (const json::exception& e) {
    throw InputError(file.string(), 0, std::string("not valid JSON: ") + e.what());
  }
  std::vector<DataSource> out;
  try {
    JsonObjectReader r(j, "manifest");
    json list;
    r.required("sources", list);
    r.finish(" (a manifest holds \"sources\")");
    if (!list.is_array() || list.empty()) throw Error("manifest.sources: expected a non-empty list of sources");
    for (size_t i = 0; i < list.size(); ++i) {
      DataSource s = source_from_json(list[i], "manifest.sources[" + std::to_string(i) + "]");
      if (s.path != "synthetic" && fs::path(s.path).is_relative()) s.path = (file.parent_path() / s.path).string();
      out.push_back(std::move(s));
    }
  } catch (const InputError&) {
    throw;
  } catch (const Error& e) {
    throw InputError(file.string(), 0, e.what());
  }
  return out;
}

std::vector<DataSource> sources_from_arguments(const std::vector<std::string>& arguments, const std::string& format,
                                               const std::string& label_pattern) {
  std::vector<DataSource> out;
  for (const auto& a : arguments) {
    if (is_manifest(a)) {
      for (auto& s : read_source_manifest(a)) out.push_back(std::move(s));
      continue;
    }
    DataSource s;
    s.path = a;
    s.format = format;
    s.label_pattern = label_pattern;
    out.push_back(std::move(s));
  }
  return out;
}

json sources_to_json(const std::vector<DataSource>& sources) {
  json list = json::array();
  for (const auto& s : sources)
    list.push_back({{"path", s.path},
                    {"format", s.format},
                    {"label_pattern", s.label_pattern},
                    {"name", s.name},
                    {"weight", s.weight}});
  return list;
}

std::vector<DataSource> sources_from_json(const json& list, const std::string& where) {
  if (!list.is_array()) throw Error(where + ": expected a list of data sources");
  std::vector<DataSource> out;
  for (size_t i = 0; i < list.size(); ++i)
    out.push_back(source_from_json(list[i], where + "[" + std::to_string(i) + "]"));
  return out;
}

std::vector<std::vector<int64_t>> clips_by_source(const std::vector<Clip>& clips, std::vector<std::string>* names) {
  std::vector<std::string> seen;
  std::vector<std::vector<int64_t>> members;
  for (int64_t i = 0; i < static_cast<int64_t>(clips.size()); ++i) {
    const auto& name = clips[static_cast<size_t>(i)].skeleton.name;
    const auto it = std::find(seen.begin(), seen.end(), name);
    if (it == seen.end()) {
      seen.push_back(name);
      members.push_back({i});
    } else {
      members[static_cast<size_t>(it - seen.begin())].push_back(i);
    }
  }
  if (names) *names = seen;
  return members;
}

std::vector<std::vector<WindowRef>> windows_by_source(const MotionDataset& dataset, const std::vector<WindowRef>& refs,
                                                     std::vector<std::string>* names) {
  const auto groups = clips_by_source(dataset.clips(), names);
  std::vector<size_t> group_of(dataset.clips().size());
  for (size_t g = 0; g < groups.size(); ++g)
    for (int64_t c : groups[g]) group_of[static_cast<size_t>(c)] = g;
  std::vector<std::vector<WindowRef>> out(groups.size());
  for (const auto& ref : refs) out[group_of[static_cast<size_t>(ref.clip)]].push_back(ref);
  return out;
}

std::map<std::string, double> source_weights(const std::vector<DataSource>& sources) {
  std::map<std::string, double> out;
  for (const auto& s : sources) out[s.name] = s.weight;
  return out;
}

const DataSource& single_source(const std::vector<DataSource>& sources, const std::string& run) {
  if (sources.size() == 1) return sources.front();
  if (sources.empty()) throw Error(run + " records no training data: pass --data");
  throw Error(run + " was trained on " + std::to_string(sources.size()) + " sources (" + describe_sources(sources) +
              "): pass --data to choose the motion this model trains on");
}

std::string normal_data_path(const std::string& p) {
  if (p == "synthetic") return p;
  auto s = fs::absolute(p).lexically_normal().string();
  while (s.size() > 1 && s.back() == '/') s.pop_back();
  return s;
}

DataSource source_for(const std::vector<DataSource>& sources, const std::string& data, const std::string& run) {
  if (data.empty()) return single_source(sources, run);
  for (const auto& s : sources)
    if (normal_data_path(s.path) == normal_data_path(data)) return s;
  DataSource out;
  if (sources.size() == 1) out = sources.front();
  out.path = data;
  out.name.clear();
  out.weight = 1.0;
  return out;
}

std::string describe_sources(const std::vector<DataSource>& sources) {
  std::string out;
  for (const auto& s : sources) out += (out.empty() ? "" : " + ") + s.path;
  return out;
}

json run_data_json(const std::vector<DataSource>& sources, const json& options) {
  json d;
  if (!sources.empty()) {
    d["path"] = sources.front().path;
    d["format"] = sources.front().format;
    d["label_pattern"] = sources.front().label_pattern;
  }
  d["sources"] = sources_to_json(sources);
  d["options"] = options;
  return d;
}

std::vector<DataSource> run_data_sources(const json& d, const std::string& where) {
  if (d.contains("sources")) return sources_from_json(d.at("sources"), where + ".sources");
  DataSource s;
  s.path = d.value("path", "");
  s.format = d.value("format", "auto");
  s.label_pattern = d.value("label_pattern", "");
  if (s.path.empty()) return {};
  s.name = default_source_name(s.path);
  return {s};
}

LoadedSources load_sources(const std::vector<DataSource>& sources, const CacheOptions& cache,
                           const std::function<void(const std::string&)>& say) {
  LoadedSources out;
  for (const auto& s : sources) {
    LoadOptions load;
    load.format = parse_format(s.format);
    load.label_pattern = s.label_pattern;
    auto loaded = load_clips_cached(s.path, load, cache);
    if (say)
      say(std::to_string(loaded.clips.size()) + " clips from " + s.path + (loaded.from_cache ? " (cache)" : "") +
          (sources.size() > 1 ? " as '" + s.name + "'" : ""));
    for (auto& c : loaded.clips) {
      c.skeleton.name = s.name;
      out.clips.push_back(std::move(c));
    }
    out.from_cache.push_back(loaded.from_cache);
  }
  // Clip names stay unique across sources: a shared stem gets its source's name.
  std::map<std::string, int> count;
  for (const auto& c : out.clips) ++count[c.name];
  for (auto& c : out.clips)
    if (count[c.name] > 1) c.name = c.skeleton.name + "/" + c.name;
  return out;
}

}  // namespace funphase::data
