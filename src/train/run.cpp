#include "funphase/train/run.h"

#include <cmath>
#include <cstdio>
#include <nlohmann/json.hpp>
#include <torch/torch.h>

#include "funphase/core/atomic_file.h"
#include "funphase/core/error.h"
#include "funphase/core/json_reader.h"
#include "funphase/train/checkpoint.h"

namespace funphase::train {
namespace fs = std::filesystem;
using nlohmann::json;

void to_json(json& j, const TrainOptions& o) {
  j = json{{"steps", o.steps},
           {"batch_size", o.batch_size},
           {"lr", o.lr},
           {"min_lr", o.min_lr},
           {"warmup_steps", o.warmup_steps},
           {"weight_decay", o.weight_decay},
           {"grad_clip", o.grad_clip},
           {"query_time_fraction", o.query_time_fraction},
           {"query_joint_fraction", o.query_joint_fraction},
           {"input_time_fraction_min", o.input_time_fraction_min},
           {"input_whole_window_share", o.input_whole_window_share},
           {"continuous_query_times", o.continuous_query_times},
           {"speed_augment", o.speed_augment},
           {"mirror_augment", o.mirror_augment},
           {"val_every", o.val_every},
           {"val_windows", o.val_windows},
           {"checkpoint_every", o.checkpoint_every},
           {"log_every", o.log_every},
           {"seed", o.seed},
           {"precision", o.precision},
           {"loss_weights",
            {{"rotation", o.weights.rotation}, {"root", o.weights.root}, {"fk", o.weights.fk}, {"foot", o.weights.foot},
             {"velocity", o.weights.velocity}, {"phase", o.weights.phase}}}};
  // Written only when on, so the configs of runs made before the option
  // existed read back as they were written (and older binaries read new
  // runs that do not use it).
  if (o.dropout > 0) j["dropout"] = o.dropout;
}

void validate(const TrainOptions& o) {
  auto refuse = [](const std::string& what, double value) {
    char text[192];
    std::snprintf(text, sizeof text, "training options: %s (got %g)", what.c_str(), value);
    throw Error(text);
  };
  if (o.steps < 1) refuse("steps must be >= 1", static_cast<double>(o.steps));
  if (o.batch_size < 1) refuse("batch_size must be >= 1", static_cast<double>(o.batch_size));
  if (!(o.lr > 0) || !std::isfinite(o.lr)) refuse("lr must be a positive number", o.lr);
  if (!(o.min_lr >= 0) || o.min_lr > o.lr) refuse("min_lr must be in [0, lr]", o.min_lr);
  if (o.warmup_steps < 0) refuse("warmup_steps must be >= 0", static_cast<double>(o.warmup_steps));
  if (!(o.weight_decay >= 0) || !std::isfinite(o.weight_decay)) refuse("weight_decay must be a number >= 0", o.weight_decay);
  const std::pair<const char*, double> shares[] = {{"query_time_fraction", o.query_time_fraction},
                                                   {"query_joint_fraction", o.query_joint_fraction},
                                                   {"input_time_fraction_min", o.input_time_fraction_min},
                                                   {"input_whole_window_share", o.input_whole_window_share},
                                                   {"mirror_augment", o.mirror_augment}};
  for (const auto& [name, v] : shares) {
    if (!(v >= 0 && v <= 1)) refuse(std::string(name) + " must be in [0, 1]", v);
  }
  if (!(o.speed_augment >= 0 && o.speed_augment < 0.5)) refuse("speed_augment must be in [0, 0.5)", o.speed_augment);
  if (!(o.dropout >= 0 && o.dropout < 1)) refuse("dropout must be in [0, 1)", o.dropout);
  if (o.query_time_fraction == 0 || o.query_joint_fraction == 0) {
    refuse("query_time_fraction and query_joint_fraction must be > 0", 0);
  }
  const std::pair<const char*, int64_t> cadences[] = {
      {"val_every", o.val_every}, {"checkpoint_every", o.checkpoint_every}, {"log_every", o.log_every}};
  for (const auto& [name, v] : cadences) {
    if (v < 0) refuse(std::string(name) + " must be >= 0", static_cast<double>(v));
  }
  if (o.val_windows < 0) refuse("val_windows must be >= 0", static_cast<double>(o.val_windows));
  if (o.precision != "fp32" && o.precision != "bf16") {
    throw Error("training options: precision '" + o.precision + "': expected fp32 or bf16");
  }
  const auto& w = o.weights;
  const std::pair<const char*, double> weights[] = {
      {"rotation", w.rotation}, {"root", w.root}, {"fk", w.fk}, {"foot", w.foot}, {"velocity", w.velocity},
      {"phase", w.phase}};
  for (const auto& [name, v] : weights) {
    if (!(v >= 0) || !std::isfinite(v)) refuse(std::string("loss weight ") + name + " must be >= 0", v);
  }
}

// Strict: a key of the wrong type (8.9 for an integer) or unknown is an
// error naming it; a key left out keeps its default.
void from_json(const json& j, TrainOptions& o) {
  TrainOptions d;
  o = d;
  // Runs written before these options existed trained without them.
  o.input_whole_window_share = 0.0;
  o.continuous_query_times = false;
  o.weights.velocity = 0.0;
  JsonObjectReader r(j, "train");
  r.optional("steps", o.steps);
  r.optional("batch_size", o.batch_size);
  r.optional("lr", o.lr);
  r.optional("min_lr", o.min_lr);
  r.optional("warmup_steps", o.warmup_steps);
  r.optional("weight_decay", o.weight_decay);
  r.optional("grad_clip", o.grad_clip);
  r.optional("query_time_fraction", o.query_time_fraction);
  r.optional("query_joint_fraction", o.query_joint_fraction);
  r.optional("input_time_fraction_min", o.input_time_fraction_min);
  r.optional("input_whole_window_share", o.input_whole_window_share);
  r.optional("continuous_query_times", o.continuous_query_times);
  r.optional("speed_augment", o.speed_augment);
  r.optional("mirror_augment", o.mirror_augment);
  r.optional("dropout", o.dropout);
  r.optional("val_every", o.val_every);
  r.optional("val_windows", o.val_windows);
  r.optional("checkpoint_every", o.checkpoint_every);
  r.optional("log_every", o.log_every);
  r.optional("seed", o.seed);
  r.optional("precision", o.precision);
  json weights = json::object();
  r.optional("loss_weights", weights);
  r.finish();
  JsonObjectReader w(weights, "train.loss_weights");
  w.optional("rotation", o.weights.rotation);
  w.optional("root", o.weights.root);
  w.optional("fk", o.weights.fk);
  w.optional("foot", o.weights.foot);
  w.optional("velocity", o.weights.velocity);
  w.optional("phase", o.weights.phase);
  w.finish();
}

namespace {

json vec3_list(const std::vector<motion::Vec3>& v) {
  json out = json::array();
  for (const auto& x : v) out.push_back({x[0], x[1], x[2]});
  return out;
}

std::vector<motion::Vec3> vec3_list_from(const json& j) {
  std::vector<motion::Vec3> out;
  for (const auto& x : j) out.push_back({x.at(0).get<double>(), x.at(1).get<double>(), x.at(2).get<double>()});
  return out;
}

}  // namespace

void save_run_config(const fs::path& dir, const RunConfig& c) {
  json model;
  nn::to_json(model, c.model);
  json train;
  to_json(train, c.train);
  RunConfigFile file;
  file.kind = RunKind::Autoencoder;
  file.body = json{{"model", model},
                   {"train", train},
                   {"data", data::run_data_json(c.sources, data::dataset_options_to_json(c.dataset))}};
  file.parent = {c.init_run, c.init_fingerprint};
  RunFolder(dir).write_config(file);
}

RunConfig load_run_config(const fs::path& dir) {
  const RunConfigFile file = RunFolder(dir).read_config(RunKind::Autoencoder);
  const json& j = file.body;
  const fs::path path = dir / run_files::kConfig;
  RunConfig c;
  read_naming_file(path.string(), "bad run config", [&] {
    nn::from_json(j.at("model"), c.model);
    from_json(j.at("train"), c.train);
    const auto& d = j.at("data");
    c.sources = data::run_data_sources(d, "data");
    c.init_run = file.parent.run;
    c.init_fingerprint = file.parent.fingerprint;
    c.dataset = data::dataset_options_from_json(d.at("options"));
  });
  return c;
}

void save_skeletons(const fs::path& dir, const std::vector<SkeletonCodes>& skeletons) {
  json list = json::array();
  for (const auto& s : skeletons) {
    json end_sites = json::array();
    for (const auto& e : s.skeleton.end_sites) end_sites.push_back(vec3_list(e));
    auto codes = s.codes.to(torch::kFloat64).contiguous();
    json code_rows = json::array();
    for (int64_t r = 0; r < codes.size(0); ++r) {
      json row = json::array();
      for (int64_t c = 0; c < codes.size(1); ++c) row.push_back(codes[r][c].item<double>());
      code_rows.push_back(row);
    }
    list.push_back({{"name", s.skeleton.name},
                    {"names", s.skeleton.names},
                    {"parents", s.skeleton.parents},
                    {"offsets", vec3_list(s.skeleton.offsets)},
                    {"euler_orders", s.skeleton.euler_orders},
                    {"end_sites", end_sites},
                    {"joint_codes", code_rows}});
  }
  write_text_atomically(dir / run_files::kSkeletons, json{{"skeletons", list}}.dump(1) + "\n");
}

std::vector<SkeletonCodes> load_skeletons(const fs::path& dir) {
  const fs::path path = dir / run_files::kSkeletons;
  json j = read_run_json(path);
  std::vector<SkeletonCodes> out;
  try {
    for (const auto& s : j.at("skeletons")) {
      SkeletonCodes sc;
      sc.skeleton.name = s.value("name", std::string());  // unnamed before sources had names
      sc.skeleton.names = s.at("names").get<std::vector<std::string>>();
      sc.skeleton.parents = s.at("parents").get<std::vector<int64_t>>();
      sc.skeleton.offsets = vec3_list_from(s.at("offsets"));
      sc.skeleton.euler_orders = s.at("euler_orders").get<std::vector<std::string>>();
      for (const auto& e : s.at("end_sites")) sc.skeleton.end_sites.push_back(vec3_list_from(e));
      sc.skeleton.validate();
      std::vector<double> flat;
      int64_t rows = 0, cols = 0;
      for (const auto& row : s.at("joint_codes")) {
        cols = static_cast<int64_t>(row.size());
        for (const auto& v : row) flat.push_back(v.get<double>());
        ++rows;
      }
      if (rows != sc.skeleton.num_joints()) throw Error("joint_codes has " + std::to_string(rows) + " rows for " +
                                                         std::to_string(sc.skeleton.num_joints()) + " joints");
      sc.codes = torch::tensor(flat, torch::kFloat64).view({rows, cols}).to(torch::kFloat32);
      out.push_back(std::move(sc));
    }
  } catch (const json::exception& e) {
    throw InputError(path.string(), 0, std::string("bad skeletons file: ") + e.what());
  } catch (const Error& e) {
    throw InputError(path.string(), 0, e.what());
  }
  if (out.empty()) throw InputError(path.string(), 0, "no skeletons");
  return out;
}

std::vector<SkeletonCodes> compute_skeleton_codes(const nn::FunPhaseConfig& config,
                                                  const std::vector<motion::Skeleton>& skeletons) {
  std::vector<SkeletonCodes> out;
  for (const auto& s : skeletons) {
    out.push_back({s, nn::joint_codes_for(config, s.adjacency(torch::kFloat64)).to(torch::kFloat32)});
  }
  return out;
}

RootStats root_stats(const data::NormalizationStats& stats, const motion::Skeleton& skeleton, torch::Device device) {
  const auto r = stats.root_of(skeleton);
  return {torch::tensor(r.mean, torch::kFloat64).to(torch::kFloat32).to(device),
          torch::tensor(r.std, torch::kFloat64).to(torch::kFloat32).to(device)};
}

TrainedModel load_trained_model(const fs::path& dir, torch::Device device) {
  TrainedModel t;
  t.dir = dir;
  t.config = load_run_config(dir);
  t.meta = data::load_dataset_meta(dir);
  t.skeletons = load_skeletons(dir);
  t.device = device;
  t.model = nn::FunPhase(t.config.model);
  t.model->to(device);
  t.step = load_inference_weights(dir / run_files::kCheckpoint, *t.model, device, json(t.config.model));
  t.model->eval();
  return t;
}

int64_t match_skeleton(const TrainedModel& trained, const motion::Skeleton& skeleton, const std::string& source) {
  for (size_t i = 0; i < trained.skeletons.size(); ++i) {
    if (trained.skeletons[i].skeleton.same_topology(skeleton)) return static_cast<int64_t>(i);
  }
  throw Error(source + ": skeleton (" + std::to_string(skeleton.num_joints()) + " joints, root '" +
              (skeleton.names.empty() ? std::string("?") : skeleton.names[0]) +
              "') matches none of the run's training skeletons (" + trained.dir.string() + ")");
}

int64_t skeleton_named(const TrainedModel& trained, const std::string& name) {
  std::string names;
  for (size_t i = 0; i < trained.skeletons.size(); ++i) {
    const auto& s = trained.skeletons[i].skeleton;
    if (s.name == name) return static_cast<int64_t>(i);
    if (names.find("'" + s.name + "'") == std::string::npos)
      names += (names.empty() ? "" : ", ") + ("'" + s.name + "'");
  }
  throw Error(trained.dir.string() + " has no skeleton named '" + name + "'; its skeletons are " +
              (names.empty() ? std::string("unnamed") : names));
}

int64_t skeleton_for(TrainedModel& trained, const motion::Skeleton& skeleton, const std::string& source) {
  if (trained.config.model.joint_code != "heat") {
    // Laplacian eigenvectors of another graph mean nothing to this model
    // (check_joint_code refuses them in training for the same reason).
    try {
      return match_skeleton(trained, skeleton, source);
    } catch (const Error& e) {
      throw Error(std::string(e.what()) + "; reading a new skeleton zero-shot needs a run trained with --joint-code heat");
    }
  }
  for (size_t i = 0; i < trained.skeletons.size(); ++i) {
    if (trained.skeletons[i].skeleton.same_topology(skeleton)) return static_cast<int64_t>(i);
  }
  try {
    auto codes = compute_skeleton_codes(trained.config.model, {skeleton});
    trained.skeletons.push_back(std::move(codes.front()));
  } catch (const std::exception& e) {
    throw Error(source + ": skeleton (" + std::to_string(skeleton.num_joints()) +
                " joints) is not one the run trained on, and its joint codes cannot be computed: " + e.what());
  }
  return static_cast<int64_t>(trained.skeletons.size()) - 1;
}

}  // namespace funphase::train
