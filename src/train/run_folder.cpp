#include "funphase/train/run_folder.h"

#include <array>
#include <cstdio>
#include <utility>

#include "funphase/core/atomic_file.h"
#include "funphase/core/checksum.h"
#include "funphase/core/error.h"
#include "funphase/core/json_reader.h"

namespace funphase::train {
namespace fs = std::filesystem;
using nlohmann::json;

namespace {

struct KindInfo {
  RunKind kind;
  const char* name;     // config.json
  const char* noun;     // messages: "a <noun> run"
  const char* article;  // "a" / "an"
  const char* trainer;  // the command that makes one
};
constexpr std::array<KindInfo, 4> kKinds{{
    {RunKind::Autoencoder, "autoencoder", "autoencoder", "an", "funphase train"},
    {RunKind::DeepPhase, "deepphase", "DeepPhase", "a", "funphase train --model deepphase"},
    {RunKind::Diffusion, "diffusion", "diffusion", "a", "funphase train-diffusion"},
    {RunKind::Controller, "controller", "controller", "a", "funphase train-controller"},
}};

const KindInfo& info(RunKind kind) {
  for (const auto& k : kKinds)
    if (k.kind == kind) return k;
  throw Error("unknown run kind");  // unreachable: every enumerator is listed
}

std::optional<RunKind> kind_named(const std::string& name) {
  for (const auto& k : kKinds)
    if (name == k.name) return k.kind;
  return std::nullopt;
}

const char* use_name(ParentUse use) { return use == ParentUse::Encoder ? "encoder" : "initial-weights"; }

// The header keys of format version 1; a body may not hold them.
constexpr std::array<const char*, 3> kHeaderKeys{{"kind", "format_version", "parent"}};

// Removes `key` from `body` and returns its string ("" when absent); throws
// naming the key when it holds anything but a string.
std::string take_string(json& body, const char* key) {
  auto it = body.find(key);
  if (it == body.end()) return "";
  if (!it->is_string()) throw Error(std::string(key) + ": expected a string, got " + it->dump());
  std::string value = it->get<std::string>();
  body.erase(it);
  return value;
}

// Format version 0 (before the header): the kind from each trainer's marker,
// the parent from where each kept it. Removes what it reads from `file.body`.
// Returns false when the object is no run config of any kind.
bool read_legacy_header(RunConfigFile& file) {
  json& body = file.body;
  file.format_version = 0;
  for (const char* key : {"format_version", "parent"}) {
    if (body.contains(key)) throw Error(std::string("kind: missing key (the file has \"") + key + "\")");
  }
  const std::string format = body.value("format", std::string());
  if (body.value("model_kind", std::string()) == "deepphase") {
    file.kind = RunKind::DeepPhase;
    body.erase("model_kind");
  } else if (format == "funphase-diffusion-run" || format == "funphase-controller-run") {
    file.kind = format == "funphase-diffusion-run" ? RunKind::Diffusion : RunKind::Controller;
    body.erase("format");
    file.parent.run = take_string(body, "ae_run");
    file.parent.fingerprint = take_string(body, "ae_fingerprint");
  } else if (body.contains("model") && body.contains("train")) {
    file.kind = RunKind::Autoencoder;
    if (auto it = body.find("init"); it != body.end()) {
      if (!it->is_object()) throw Error("init: expected an object, got " + it->dump());
      json init = *it;
      body.erase(it);
      file.parent.run = take_string(init, "run");
      file.parent.fingerprint = take_string(init, "fingerprint");
    }
  } else {
    return false;
  }
  return true;
}

// Reads the header's parent into `parent`; returns the use it names.
ParentUse read_parent(const json& j, ParentRun& parent) {
  JsonObjectReader r(j, "parent");
  r.required("run", parent.run);
  r.optional("fingerprint", parent.fingerprint);
  std::string use;
  r.required("use", use);
  r.finish();
  if (parent.run.empty()) throw Error("parent.run: empty");
  if (use == "encoder") return ParentUse::Encoder;
  if (use == "initial-weights") return ParentUse::InitialWeights;
  throw Error("parent.use: \"" + use + "\" (expected \"encoder\" or \"initial-weights\")");
}

// Format version 1 and later: the header keys, moved out of `file.body`.
void read_header(RunConfigFile& file) {
  json& body = file.body;
  const json& kind = body.at("kind");
  if (!kind.is_string()) throw Error("kind: expected a string, got " + kind.dump());
  const auto known = kind_named(kind.get<std::string>());
  if (!known) throw Error("kind: \"" + kind.get<std::string>() + "\" is no run kind this funphase knows");
  file.kind = *known;
  if (!body.contains("format_version")) throw Error("format_version: missing key");
  const json& version = body.at("format_version");
  if (!version.is_number_integer() || version.get<int64_t>() < 1)
    throw Error("format_version: expected an integer from 1, got " + version.dump());
  file.format_version = version.get<int64_t>();
  if (file.format_version > kRunFormatVersion)
    throw Error("format_version " + std::to_string(file.format_version) + ": written by a newer funphase (this one reads up to " +
                std::to_string(kRunFormatVersion) + ")");
  if (body.contains("parent")) {
    const ParentUse named = read_parent(body.at("parent"), file.parent);
    const std::optional<ParentUse> use = parent_use_of(file.kind);
    if (!use) throw Error(std::string("parent: ") + run_kind_phrase(file.kind) + " has none");
    if (*use != named)
      throw Error(std::string("parent.use: \"") + use_name(named) + "\", but " + run_kind_phrase(file.kind) +
                  "'s parent is its " + (*use == ParentUse::Encoder ? "encoder (\"encoder\")" : "starting point (\"initial-weights\")"));
  }
  for (const char* key : kHeaderKeys) body.erase(key);
}

// config.json of `dir` parsed and its header read, whatever its kind. Throws
// funphase::InputError naming the folder or the file.
RunConfigFile parse_config(const fs::path& dir) {
  if (!fs::is_directory(dir)) throw InputError(dir.string(), 0, "not a run folder (no such folder)");
  const fs::path path = dir / run_files::kConfig;
  if (!fs::exists(path)) throw InputError(dir.string(), 0, "not a run folder (no config.json)");
  RunConfigFile file;
  file.body = read_run_json(path);
  if (!file.body.is_object()) throw InputError(path.string(), 0, "expected a JSON object");
  try {
    if (!file.body.contains("kind")) {
      if (!read_legacy_header(file)) throw Error("no \"kind\": not the config of a funphase run");
    } else {
      read_header(file);
    }
  } catch (const InputError&) {
    throw;
  } catch (const Error& e) {
    throw InputError(path.string(), 0, e.what());
  } catch (const json::exception& e) {
    throw InputError(path.string(), 0, std::string("malformed run header: ") + e.what());
  }
  return file;
}

}  // namespace

const char* run_kind_name(RunKind kind) { return info(kind).name; }

std::optional<ParentUse> parent_use_of(RunKind kind) {
  switch (kind) {
    case RunKind::Autoencoder: return ParentUse::InitialWeights;
    case RunKind::Diffusion:
    case RunKind::Controller: return ParentUse::Encoder;
    case RunKind::DeepPhase: break;
  }
  return std::nullopt;
}

std::string run_kind_phrase(RunKind kind) {
  const KindInfo& k = info(kind);
  return std::string(k.article) + " " + k.noun + " run";
}

bool RunFolder::has_checkpoint() const { return fs::is_regular_file(checkpoint_path()); }

std::optional<RunKind> RunFolder::kind() const {
  try {
    if (!fs::is_regular_file(config_path())) return std::nullopt;
    return parse_config(dir_).kind;
  } catch (const std::exception&) {
    return std::nullopt;
  }
}

RunConfigFile RunFolder::read_config(RunKind expected) const {
  RunConfigFile file = parse_config(dir_);
  const fs::path path = config_path();
  if (file.kind != expected) {
    throw InputError(path.string(), 0, run_kind_phrase(file.kind) + ", not " + run_kind_phrase(expected) +
                                           " (train one with " + info(expected).trainer + ")");
  }
  if (parent_use_of(file.kind) == ParentUse::Encoder && !file.parent.empty())
    check_parent_run(path, file.parent.run, file.parent.fingerprint);
  return file;
}

void RunFolder::write_config(const RunConfigFile& file) const {
  if (!file.body.is_object()) throw Error(config_path().string() + ": a run config's body must be a JSON object");
  for (const char* key : kHeaderKeys) {
    if (file.body.contains(key)) throw Error(config_path().string() + ": the body holds the header key \"" + key + "\"");
  }
  // The header first, so a reader of the file sees what it is at the top.
  nlohmann::ordered_json j;
  j["kind"] = run_kind_name(file.kind);
  j["format_version"] = kRunFormatVersion;
  if (!file.parent.empty()) {
    const std::optional<ParentUse> use = parent_use_of(file.kind);
    if (!use) throw Error(config_path().string() + ": " + run_kind_phrase(file.kind) + " has no parent");
    j["parent"] = {{"run", file.parent.run}, {"fingerprint", file.parent.fingerprint}, {"use", use_name(*use)}};
  }
  for (const auto& [key, value] : file.body.items()) j[key] = nlohmann::ordered_json::parse(value.dump());
  fs::create_directories(dir_);
  write_text_atomically(config_path(), j.dump(2) + "\n");
}

void RunFolder::write_metrics(const json& metrics) const { write_text_atomically(metrics_path(), metrics.dump(2) + "\n"); }

void RunFolder::check_open(RunKind kind, bool resume) const {
  // A config.json that is there but cannot be read says why (a newer
  // format, a broken header) rather than passing for "no run".
  const bool configured = fs::exists(config_path());
  const RunKind found = configured ? parse_config(dir_).kind : kind;
  if (!resume) {
    if (!has_checkpoint()) return;
    if (configured && found != kind)
      throw Error(dir_.string() + ": already holds " + run_kind_phrase(found) + "; choose another --out");
    throw Error(dir_.string() + ": already holds a trained " + info(kind).noun +
                " run; pass --resume to continue it, or choose another --out");
  }
  if (!fs::is_directory(dir_)) throw Error(dir_.string() + ": not a run folder (no such folder), so nothing to --resume");
  if (!configured) throw Error(dir_.string() + ": not a run folder (no readable config.json), so nothing to --resume");
  if (found != kind)
    throw Error(dir_.string() + ": " + run_kind_phrase(found) + ", not " + run_kind_phrase(kind) + "; --resume continues a run of its own kind");
  if (!has_checkpoint()) throw Error(dir_.string() + ": no checkpoint.pt yet, so nothing to --resume (train it afresh)");
}

json read_run_json(const fs::path& path) {
  if (!fs::exists(path)) throw InputError(path.string(), 0, "missing (is this a funphase run folder?)");
  try {
    return json::parse(read_file(path));
  } catch (const json::exception& e) {
    throw InputError(path.string(), 0, std::string("malformed JSON: ") + e.what());
  }
}

std::string run_fingerprint(const fs::path& run_dir) {
  const fs::path checkpoint = run_dir / run_files::kCheckpoint;
  if (!fs::is_regular_file(checkpoint))
    throw Error(run_dir.string() + ": not a run folder (no " + run_files::kCheckpoint + ")");
  const std::string bytes = read_file(checkpoint);
  const uint64_t h = checksum(bytes.data(), bytes.size());
  char hex[17];
  std::snprintf(hex, sizeof hex, "%016llx", static_cast<unsigned long long>(h));
  return hex;
}

void check_parent_run(const fs::path& child_config, const fs::path& parent_run, const std::string& recorded) {
  if (recorded.empty()) return;  // written before fingerprints were recorded
  std::string now;
  try {
    now = run_fingerprint(parent_run);
  } catch (const Error& e) {
    throw Error(child_config.string() + ": the run it was built on cannot be read (" + e.what() + ")");
  }
  if (now != recorded)
    throw Error(child_config.string() + ": the autoencoder run " + parent_run.string() +
                " has changed since this run was built on it (checkpoint fingerprint " + now + ", recorded " +
                recorded + "); its latents mean something else now: retrain this run on it");
}

}  // namespace funphase::train
