#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>

#include <nlohmann/json.hpp>

#include "funphase/core/atomic_file.h"
#include "funphase/core/error.h"
#include "funphase/core/json_reader.h"
#include "funphase/data/dataset.h"

namespace fs = std::filesystem;
using nlohmann::json;

namespace funphase::data {
namespace {

constexpr int kMetaVersion = 1;
constexpr const char* kMetaFile = "dataset_meta.json";

json tensor_rows(const torch::Tensor& t) {
  torch::Tensor c = t.to(torch::kFloat64).contiguous();
  json rows = json::array();
  for (int64_t i = 0; i < c.size(0); ++i) {
    std::vector<double> row(c[i].data_ptr<double>(), c[i].data_ptr<double>() + c.size(1));
    rows.push_back(row);
  }
  return rows;
}

torch::Tensor rows_tensor(const json& rows, int64_t joints, const std::string& file, const char* what) {
  if (!rows.is_array() || static_cast<int64_t>(rows.size()) != joints)
    throw InputError(file, 0, std::string(what) + " must have one row per joint (" + std::to_string(joints) + ")");
  torch::Tensor t = torch::empty({joints, 6}, torch::kFloat64);
  for (int64_t j = 0; j < joints; ++j) {
    auto row = rows[j].get<std::vector<double>>();
    if (row.size() != 6) throw InputError(file, 0, std::string(what) + " rows must have 6 values");
    for (int k = 0; k < 6; ++k) t[j][k] = row[k];
  }
  return t.to(torch::kFloat32);
}

}  // namespace

json dataset_options_to_json(const DatasetOptions& o) {
  return json{{"fps", o.fps},
              {"window_frames", o.window_frames},
              {"stride", o.stride},
              {"val_fraction", o.val_fraction},
              {"test_fraction", o.test_fraction},
              {"seed", o.seed},
              {"split_in_time", o.split_in_time}};
}

DatasetOptions dataset_options_from_json(const json& j) {
  DatasetOptions o;
  JsonObjectReader r(j, "options");
  r.optional("fps", o.fps);
  r.optional("window_frames", o.window_frames);
  r.optional("stride", o.stride);
  r.optional("val_fraction", o.val_fraction);
  r.optional("test_fraction", o.test_fraction);
  r.optional("seed", o.seed);
  r.optional("split_in_time", o.split_in_time);
  r.finish();
  return o;
}

namespace {
json meta_json(const DatasetMeta& meta) {
  json j;
  j["format"] = "funphase-dataset-meta";
  j["version"] = kMetaVersion;
  j["options"] = dataset_options_to_json(meta.options);
  j["label_values"] = meta.label_values;
  j["stats"]["root_mean"] = meta.stats.root_mean;
  j["stats"]["root_std"] = meta.stats.root_std;
  json topologies = json::array();
  for (const auto& t : meta.stats.topologies)
    topologies.push_back({{"names", t.names},
                          {"parents", t.parents},
                          {"rot6d_mean", tensor_rows(t.rot6d_mean)},
                          {"rot6d_std", tensor_rows(t.rot6d_std)},
                          {"root_mean", t.root.mean},
                          {"root_std", t.root.std}});
  j["stats"]["topologies"] = topologies;
  if (!meta.clip_fingerprint.empty()) j["clips"] = {{"count", meta.clip_count}, {"fingerprint", meta.clip_fingerprint}};
  return j;
}
}  // namespace

std::string clips_fingerprint(const std::vector<Clip>& clips) {
  uint64_t hash = 14695981039346656037ull;  // FNV-1a, 64 bits
  auto mix = [&hash](const void* data, size_t bytes) {
    const auto* p = static_cast<const unsigned char*>(data);
    for (size_t i = 0; i < bytes; ++i) {
      hash ^= p[i];
      hash *= 1099511628211ull;
    }
  };
  for (const auto& clip : clips) {
    mix(clip.name.data(), clip.name.size() + 1);  // with its terminator: "ab"+"c" is not "a"+"bc"
    const int64_t frames = clip.num_frames();
    mix(&clip.fps, sizeof clip.fps);
    mix(&frames, sizeof frames);
    for (const torch::Tensor& t : {clip.rotations, clip.root_positions}) {
      const torch::Tensor c = t.to(torch::kFloat32).contiguous();
      mix(c.data_ptr(), static_cast<size_t>(c.numel()) * sizeof(float));
    }
    for (const auto& offset : clip.skeleton.offsets) mix(offset.data(), sizeof(double) * offset.size());  // bone lengths
    for (const auto& [kind, value] : clip.labels) {
      mix(kind.data(), kind.size() + 1);
      mix(value.data(), value.size() + 1);
    }
  }
  char hex[17];
  std::snprintf(hex, sizeof hex, "%016llx", static_cast<unsigned long long>(hash));
  return hex;
}

void save_dataset_meta(const fs::path& dir, const DatasetMeta& meta) {
  // 17 significant digits: the statistics read back bit for bit.
  write_text_atomically(dir / kMetaFile, meta_json(meta).dump(1) + "\n");
}

namespace {
// Equal structure and strings, numbers within a relative 1e-6: statistics
// recomputed from the same clips on another CPU (other vector instructions in
// sin, cos, sqrt) differ in the last bits, not more.
bool nearly_equal(const json& a, const json& b) {
  if (a.is_number() && b.is_number()) {
    const double x = a.get<double>(), y = b.get<double>();
    return std::abs(x - y) <= 1e-6 * std::max({1.0, std::abs(x), std::abs(y)});
  }
  if (a.type() != b.type() || a.size() != b.size()) return false;
  if (a.is_object()) {
    for (auto it = a.begin(); it != a.end(); ++it)
      if (!b.contains(it.key()) || !nearly_equal(it.value(), b.at(it.key()))) return false;
    return true;
  }
  if (a.is_array()) {
    for (size_t i = 0; i < a.size(); ++i)
      if (!nearly_equal(a[i], b[i])) return false;
    return true;
  }
  return a == b;
}
}  // namespace

void check_same_dataset(const fs::path& dir, const DatasetMeta& current, const std::string& data_path) {
  const DatasetMeta saved_meta = load_dataset_meta(dir);
  if (!saved_meta.stats.root_per_topology && saved_meta.stats.topologies.size() > 1) {
    // Its windows were normalised with the pooled root statistics; this
    // funphase normalises each topology with its own.
    throw Error((dir / kMetaFile).string() + ": this run was trained on " +
                std::to_string(saved_meta.stats.topologies.size()) +
                " skeleton topologies before root statistics were kept per topology; resuming it would normalise "
                "them differently: finish it with the funphase that started it, or start a new run");
  }
  const json saved = meta_json(saved_meta);
  json now = meta_json(current);
  if (!saved.contains("clips")) now.erase("clips");  // metadata from before fingerprints: what it has
  if (nearly_equal(saved, now)) return;
  // Name the first part that differs, so the user knows what changed.
  std::string what;
  if (!nearly_equal(saved.at("options"), now.at("options"))) what = "the dataset options";
  else if (saved.at("label_values") != now.at("label_values")) what = "the label values";
  else if (saved.at("stats").at("topologies").size() != now.at("stats").at("topologies").size()) what = "the skeletons";
  else if (!nearly_equal(saved.at("stats"), now.at("stats")))
    what = "the normalisation statistics (clips added, removed or changed)";
  else
    what = "the clips (" + std::to_string(current.clip_count) + " now, " + std::to_string(saved_meta.clip_count) +
           " then; their fingerprint " + current.clip_fingerprint + " against " + saved_meta.clip_fingerprint +
           ": a clip renamed or changed too little to move the statistics)";
  throw Error((dir / kMetaFile).string() + ": " + data_path + " is not the data this run was trained on: " + what +
              " differ from those saved when it started; resume with the same data, or start a new run");
}

DatasetMeta load_dataset_meta(const fs::path& dir) {
  const fs::path path = dir / kMetaFile;
  const std::string file = path.string();
  json j;
  try {
    j = json::parse(read_file(path));
  } catch (const json::exception& e) {
    throw InputError(file, 0, std::string("not valid JSON: ") + e.what());
  } catch (const Error& e) {
    throw InputError(file, 0, "cannot read the dataset metadata");
  }
  DatasetMeta meta;
  try {
    if (j.value("format", "") != "funphase-dataset-meta") throw InputError(file, 0, "not a funphase dataset meta file");
    if (j.value("version", 0) != kMetaVersion)
      throw InputError(file, 0, "version " + std::to_string(j.value("version", 0)) + " is not supported (expected " +
                                    std::to_string(kMetaVersion) + ")");
    meta.options = dataset_options_from_json(j.at("options"));
    if (j.contains("clips")) {
      meta.clip_count = j.at("clips").at("count").get<int64_t>();
      meta.clip_fingerprint = j.at("clips").at("fingerprint").get<std::string>();
    }
    meta.label_values = j.at("label_values").get<std::map<std::string, std::vector<std::string>>>();
    const json& s = j.at("stats");
    meta.stats.root_mean = s.at("root_mean").get<std::vector<double>>();
    meta.stats.root_std = s.at("root_std").get<std::vector<double>>();
    if (meta.stats.root_mean.size() != 3 || meta.stats.root_std.size() != 3)
      throw InputError(file, 0, "root_mean and root_std must have 3 values");
    for (const json& t : s.at("topologies")) {
      NormalizationStats::Topology topo;
      topo.names = t.at("names").get<std::vector<std::string>>();
      topo.parents = t.at("parents").get<std::vector<int64_t>>();
      if (topo.names.size() != topo.parents.size()) throw InputError(file, 0, "names and parents differ in length");
      const int64_t joints = static_cast<int64_t>(topo.names.size());
      topo.rot6d_mean = rows_tensor(t.at("rot6d_mean"), joints, file, "rot6d_mean");
      topo.rot6d_std = rows_tensor(t.at("rot6d_std"), joints, file, "rot6d_std");
      // Runs from before per-topology statistics: the pooled ones (what they
      // trained with).
      if (!t.contains("root_mean")) meta.stats.root_per_topology = false;
      topo.root.mean = t.value("root_mean", meta.stats.root_mean);
      topo.root.std = t.value("root_std", meta.stats.root_std);
      if (topo.root.mean.size() != 3 || topo.root.std.size() != 3)
        throw InputError(file, 0, "topology " + std::to_string(meta.stats.topologies.size()) +
                                      ": root_mean and root_std must have 3 values");
      meta.stats.topologies.push_back(std::move(topo));
    }
  } catch (const json::exception& e) {
    throw InputError(file, 0, std::string("malformed dataset metadata: ") + e.what());
  } catch (const InputError&) {
    throw;
  } catch (const Error& e) {  // the strict options reader names the key; this names the file
    throw InputError(file, 0, e.what());
  }
  try {
    validate_dataset_options(meta.options);
  } catch (const Error& e) {
    throw InputError(file, 0, e.what());
  }
  return meta;
}

}  // namespace funphase::data
