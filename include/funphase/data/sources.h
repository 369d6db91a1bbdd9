// Motion from several folders in one dataset (one model for every skeleton):
// each folder is a data source with its own format and labels, a name its
// skeleton is known by, and a share of every training batch.
//
//   funphase train --data ../shared/data/mann_dog --data ../shared/data/bandai_namco --fps 30
//   funphase train --data zoo.json          # a manifest: {"sources": [{"path": ..., "weight": 2}, ...]}
//
//   auto sources = resolve_sources(parse_data_arguments(args, "auto", ""));
//   auto clips = load_sources(sources, cache, say).clips;   // skeleton.name set per source
#pragma once

#include <filesystem>
#include <functional>
#include <map>
#include <string>
#include <vector>

#include <nlohmann/json_fwd.hpp>

#include "funphase/data/cache.h"
#include "funphase/data/clip.h"
#include "funphase/data/dataset.h"

namespace funphase::data {

struct DataSource {
  std::string path;             // BVH folder or file, or "synthetic" (the embedded set)
  std::string format = "auto";  // loaders.h format_name
  std::string label_pattern;    // generic folders: regex with one capture group
  // The name of the source's skeleton (motion::Skeleton::name) and of its
  // share of the split and of each batch; "" until resolve_sources gives it
  // default_source_name(path).
  std::string name;
  double weight = 1.0;          // relative share of each training batch, finite and > 0
};

// The last component of `path` without a BVH extension: "bandai_namco" for
// "../shared/data/bandai_namco/", "walk" for "clips/walk.bvh", "synthetic".
std::string default_source_name(const std::string& path);

// Gives every unnamed source its default name, then throws funphase::Error
// for no sources, an empty path, an unknown format, a weight that is not
// finite and positive, or two sources with one name (naming both and
// saying how to tell them apart).
std::vector<DataSource> resolve_sources(std::vector<DataSource> sources);

// A manifest file: {"sources": [{"path", "format", "label_pattern", "name",
// "weight"}, ...]}, only "path" required; relative paths are taken from the
// manifest's folder. Unknown keys and wrong types are refused: throws
// funphase::InputError naming the file and the key.
std::vector<DataSource> read_source_manifest(const std::filesystem::path& file);

// What --data (repeatable) says: each argument is a folder, a BVH file,
// "synthetic", or a manifest (a .json file, expanded in place); `format` and
// `label_pattern` (--format, --label-pattern) apply to the arguments that
// are not manifests. Not yet resolved (names may be empty).
std::vector<DataSource> sources_from_arguments(const std::vector<std::string>& arguments, const std::string& format,
                                               const std::string& label_pattern);

// As run folders record them: [{"path", "format", "label_pattern", "name",
// "weight"}, ...], and back (throws funphase::Error naming `where` and the key).
nlohmann::json sources_to_json(const std::vector<DataSource>& sources);
std::vector<DataSource> sources_from_json(const nlohmann::json& list, const std::string& where);

// The clips of each source (those sharing a skeleton name), in first-seen
// order: indices into `clips`; `names` (when given) gets the names in the same order.
std::vector<std::vector<int64_t>> clips_by_source(const std::vector<Clip>& clips,
                                                  std::vector<std::string>* names = nullptr);

// `refs` (windows of `dataset`) grouped as clips_by_source groups its clips,
// in that order, each group in the order of `refs`; a source with no window
// in `refs` gets an empty group.
std::vector<std::vector<WindowRef>> windows_by_source(const MotionDataset& dataset, const std::vector<WindowRef>& refs,
                                                     std::vector<std::string>* names = nullptr);

// name -> weight of every source (what training draws batches by).
std::map<std::string, double> source_weights(const std::vector<DataSource>& sources);

// The one source of a run that later commands (train-diffusion,
// train-controller) default their --data to. Throws funphase::Error when
// `run` records none or several (naming them, and asking for --data).
const DataSource& single_source(const std::vector<DataSource>& sources, const std::string& run);

// A --data path as runs are compared by: absolute, normalised, without a
// trailing '/' ("synthetic" stays itself).
std::string normal_data_path(const std::string& path);

// What later commands read when their --data is `data`: with `data` empty
// the run's single_source; else the run's source of that folder (same
// absolute normalised path) with its format and labels; else `data` with the
// only source's format and labels (one source: its data moved), or in format
// auto (several). Throws as single_source for an empty `data`.
DataSource source_for(const std::vector<DataSource>& sources, const std::string& data, const std::string& run);

// For messages: "PATH" for one source, "PATH1 + PATH2 + ..." for several.
std::string describe_sources(const std::vector<DataSource>& sources);

// A run folder's "data" object: {"path", "format", "label_pattern"} of the
// first source (what runs wrote before there were several), "sources" (the
// list) and `options` under "options"; and back: a "data" without "sources"
// is one source (named by default_source_name). Throws funphase::Error.
nlohmann::json run_data_json(const std::vector<DataSource>& sources, const nlohmann::json& options);
std::vector<DataSource> run_data_sources(const nlohmann::json& data, const std::string& where);

struct LoadedSources {
  std::vector<Clip> clips;           // every source's clips in source order, skeleton.name = the source's name
  std::vector<bool> from_cache;      // per source
};

// Loads every source (resolved) through the clip cache. Clip names that two
// sources share get "<source name>/" in front, so names stay unique. `say`
// gets one line per source ("412 clips from PATH (cache) as 'NAME'").
LoadedSources load_sources(const std::vector<DataSource>& sources, const CacheOptions& cache,
                           const std::function<void(const std::string&)>& say = {});

}  // namespace funphase::data
