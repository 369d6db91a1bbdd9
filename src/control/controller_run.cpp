#include "funphase/control/controller_run.h"

#include <algorithm>
#include <cmath>
#include <random>

#include <nlohmann/json.hpp>
#include <torch/torch.h>

#include "funphase/core/atomic_file.h"
#include "funphase/core/error.h"
#include "funphase/core/json_reader.h"
#include "funphase/core/text.h"
#include "funphase/runtime/tensor_values.h"
#include "funphase/train/checkpoint.h"
#include "funphase/train/run.h"
#include "funphase/train/same_statistics.h"
#include "funphase/train/schedule.h"
#include "funphase/train/step_driver.h"
#include "funphase/train/training_loop.h"

namespace funphase::control {
namespace fs = std::filesystem;
using nlohmann::json;

// The controller run's own file (the common ones: train/run_folder.h).
constexpr const char* kStartsFile = "start_states.json";

namespace {

json skeleton_to_json(const motion::Skeleton& s) {
  json end_sites = json::array();
  for (const auto& e : s.end_sites) end_sites.push_back(e);
  return json{{"names", s.names}, {"parents", s.parents}, {"offsets", s.offsets},
              {"euler_orders", s.euler_orders}, {"end_sites", end_sites}};
}

motion::Skeleton skeleton_from_json(const json& j) {
  motion::Skeleton s;
  s.names = j.at("names").get<std::vector<std::string>>();
  s.parents = j.at("parents").get<std::vector<int64_t>>();
  s.offsets = j.at("offsets").get<std::vector<motion::Vec3>>();
  s.euler_orders = j.at("euler_orders").get<std::vector<std::string>>();
  s.end_sites = j.at("end_sites").get<std::vector<std::vector<motion::Vec3>>>();
  s.validate();
  return s;
}

torch::Tensor from_vector(const std::vector<double>& v) {
  return torch::tensor(v, torch::kFloat64).to(torch::kFloat32);
}

// The training matrices of every clip, concatenated.
struct Matrices {
  torch::Tensor input, gating, output;
  int64_t frames() const { return input.defined() ? input.size(0) : 0; }
};

Matrices concat(std::vector<FramePairs>& parts) {
  Matrices m;
  if (parts.empty()) return m;
  std::vector<torch::Tensor> i, g, o;
  for (auto& p : parts) {
    i.push_back(p.input);
    g.push_back(p.gating);
    o.push_back(p.output);
  }
  m.input = torch::cat(i, 0).contiguous();
  m.gating = torch::cat(g, 0).contiguous();
  m.output = torch::cat(o, 0).contiguous();
  return m;
}

double mean_loss(ControllerNet& net, const Matrices& m, const torch::Tensor& rows) {
  torch::NoGradGuard no_grad;
  net->eval();
  double sum = 0;
  const int64_t n = rows.size(0);
  for (int64_t first = 0; first < n; first += 1024) {
    auto r = rows.slice(0, first, std::min(n, first + 1024));
    auto y = net->forward(net->normalize_input(m.input.index_select(0, r)),
                          net->normalize_gating(m.gating.index_select(0, r)));
    sum += torch::mse_loss(y, net->normalize_output(m.output.index_select(0, r)), torch::Reduction::Sum).item<double>();
  }
  net->train();
  return sum / static_cast<double>(n * m.output.size(1));
}

// The start state of each style, as load_trained_controller() reads them.
void save_start_states(const fs::path& path, const std::map<std::string, StartState>& starts) {
  json sj = json::object();
  for (const auto& [name, s] : starts) {
    sj[name] = json{{"clip", s.clip}, {"frame", s.frame}, {"pose", to_doubles(s.pose)},
                    {"trajectory", to_doubles(s.trajectory)},
                    {"phase", s.phase.defined() ? json(to_doubles(s.phase)) : json(nullptr)}};
  }
  write_text_atomically(path, sj.dump() + "\n");
}

// The net's buffers (its feature statistics, as set from the clips given)
// copied before a resume loads the checkpoint's over them.
std::vector<std::pair<std::string, torch::Tensor>> buffer_copies(const ControllerNetImpl& net) {
  std::vector<std::pair<std::string, torch::Tensor>> out;
  for (const auto& b : net.named_buffers()) out.emplace_back(b.key(), b.value().clone());
  return out;
}

// A resume must train on the clips the run started on: the statistics the
// checkpoint holds against those the clips given produce.
void check_same_features(const std::string& checkpoint, const ControllerNetImpl& net,
                         const std::vector<std::pair<std::string, torch::Tensor>>& fresh) {
  const auto loaded = net.named_buffers();
  std::vector<train::SavedStatistic> statistics;
  for (const auto& [name, now] : fresh) statistics.push_back({name, loaded[name], now});
  train::check_same_statistics(checkpoint, statistics,
                               "the clips' features differ from those this run started on (clips changed, added "
                               "or removed); resume on the run's data, or start a new run");
}

}  // namespace

void save_controller_run_info(const fs::path& dir, const ControllerRunInfo& info) {
  train::RunConfigFile file;
  file.kind = train::RunKind::Controller;
  file.parent = {info.ae_run, info.ae_fingerprint};
  file.body = json{{"controller", info.config},
                   {"layout", info.layout},
                   {"phase", phase_source_name(info.phase)},
                   {"data_path", info.data_path},
                   {"data_format", info.data_format},
                   {"label_pattern", info.label_pattern},
                   {"fps", info.fps},
                   {"styles", info.styles},
                   {"skeleton", skeleton_to_json(info.skeleton)}};
  train::RunFolder(dir).write_config(file);
}

ControllerRunInfo load_controller_run_info(const fs::path& dir) {
  const fs::path path = dir / train::run_files::kConfig;
  const train::RunConfigFile file = train::RunFolder(dir).read_config(train::RunKind::Controller);
  ControllerRunInfo info;
  read_naming_file(path.string(), "malformed controller run config", [&] {
    JsonObjectReader r(file.body, "config");
    std::string phase;
    json skeleton;
    r.required("controller", info.config);
    r.required("layout", info.layout);
    r.required("phase", phase);
    info.phase = parse_phase_source(phase);
    info.ae_run = file.parent.run;
    info.ae_fingerprint = file.parent.fingerprint;
    info.data_format = "auto";
    r.optional("data_path", info.data_path);
    r.optional("data_format", info.data_format);
    r.optional("label_pattern", info.label_pattern);
    r.required("fps", info.fps);
    r.required("styles", info.styles);
    r.required("skeleton", skeleton);
    info.skeleton = skeleton_from_json(skeleton);
    r.finish();
  });
  return info;
}

namespace {

// The feature layout (sizes of the pose, trajectory, style and phase parts)
// of a controller for `clips`, and the network sizes that follow from it.
void resolve_layout(ControllerRunInfo& info, const std::vector<ControllerClip>& clips) {
  auto& cfg = info.config;
  auto& L = info.layout;
  L.joints = info.skeleton.num_joints();
  L.past = cfg.features.past_samples;
  L.future = cfg.features.future_samples;
  L.step_frames = trajectory_step_frames(cfg.features, info.fps);
  L.styles = cfg.features.use_style ? static_cast<int64_t>(info.styles.size()) : 0;
  if (L.styles == 0) info.styles.clear();
  L.phase_dim = 0;
  if (info.phase != PhaseSource::None) {
    for (const auto& c : clips) {
      if (!c.phase.defined()) throw Error(c.clip.name + ": no phase vectors (phase source " +
                                          phase_source_name(info.phase) + ")");
      if (L.phase_dim == 0) L.phase_dim = c.phase.size(1);
      if (c.phase.size(1) != L.phase_dim) throw Error(c.clip.name + ": phase vectors of another size");
    }
  }
  cfg.net.input_dim = L.input_dim();
  cfg.net.gating_dim = L.gating_dim();
  cfg.net.output_dim = L.output_dim();
  cfg.net.validate("controller network");
}

// The training and validation frame pairs of `clips`, and a start state per
// style (the first train clip of each), in the layout of `info`.
struct ControllerData {
  Matrices train, val;
  std::map<std::string, StartState> starts;
};

ControllerData controller_data(const ControllerRunInfo& info, const std::vector<ControllerClip>& clips) {
  const auto& L = info.layout;
  std::vector<FramePairs> train_parts, val_parts;
  std::map<std::string, StartState> starts;
  for (const auto& c : clips) {
    if (!c.clip.skeleton.same_topology(info.skeleton)) {
      throw Error(c.clip.name + ": skeleton differs from the controller's (" + info.skeleton.names.front() +
                  ", " + std::to_string(info.skeleton.num_joints()) + " joints); one controller drives one skeleton");
    }
    if (std::abs(c.clip.fps - info.fps) > 1e-6) {
      throw Error(c.clip.name + ": at " + std::to_string(c.clip.fps) + " fps, the controller's rate is " +
                  std::to_string(info.fps));
    }
    if (c.clip.num_frames() < 2) continue;
    if (c.phase.defined() && c.phase.size(0) != c.clip.num_frames()) {
      throw Error(c.clip.name + ": " + std::to_string(c.phase.size(0)) + " phase vectors for " +
                  std::to_string(c.clip.num_frames()) + " frames");
    }
    torch::Tensor style;
    std::string style_name;
    if (L.styles > 0) {
      style = torch::zeros({L.styles});
      auto it = c.clip.labels.find("style");
      if (it != c.clip.labels.end()) {
        auto pos = std::find(info.styles.begin(), info.styles.end(), it->second);
        if (pos != info.styles.end()) {
          style[pos - info.styles.begin()] = 1.0;
          style_name = it->second;
        }
      }
    }
    auto f = clip_features(c.clip);
    auto pairs = frame_pairs(f, L, c.phase, style);
    if (!c.validation && !starts.count(style_name)) {
      // Far enough into the clip that the past trajectory is real motion.
      const int64_t t = std::min<int64_t>(L.past * L.step_frames, c.clip.num_frames() - 2);
      StartState s;
      s.clip = c.clip.name;
      s.frame = t;
      s.pose = f.pose[t].clone();
      s.trajectory = trajectory_features(f, L)[t].clone();
      if (L.phase_dim > 0) s.phase = c.phase[t].to(torch::kFloat32).clone();
      starts[style_name] = s;
    }
    (c.validation ? val_parts : train_parts).push_back(std::move(pairs));
  }
  ControllerData d{concat(train_parts), concat(val_parts), std::move(starts)};
  if (d.train.frames() == 0) throw Error("no training frames for the controller (no train clip of 2 frames or more)");
  return d;
}

// One step's loss: `batch` frames drawn with `rng`, normalised, MSE of the
// network's output against the next pose.
torch::Tensor batch_loss(ControllerNet& net, const Matrices& train_m, int64_t batch, std::mt19937_64& rng) {
  std::uniform_int_distribution<int64_t> pick(0, train_m.frames() - 1);
  std::vector<int64_t> rows(static_cast<size_t>(batch));
  for (auto& r : rows) r = pick(rng);
  // Dropout draws from torch's generator: seeded per step for exact resume.
  torch::manual_seed(static_cast<uint64_t>(rng()));
  auto idx = torch::tensor(rows, torch::kInt64);
  auto x = net->normalize_input(train_m.input.index_select(0, idx));
  auto g = net->normalize_gating(train_m.gating.index_select(0, idx));
  auto y = net->normalize_output(train_m.output.index_select(0, idx));
  return torch::mse_loss(net->forward(x, g), y);
}

// Up to `wanted` (at least 1) rows spread evenly over `frames` (> 0).
torch::Tensor spread_rows(int64_t frames, int64_t wanted) {
  const int64_t n = std::min(frames, std::max<int64_t>(1, wanted));
  return torch::linspace(0, static_cast<double>(frames - 1), n, torch::kFloat64).round().to(torch::kInt64);
}

void write_metrics(const fs::path& dir, int64_t steps, const ControllerTrainResult& result) {
  auto finite_or_null = [](double v) { return std::isfinite(v) ? json(v) : json(nullptr); };
  train::RunFolder(dir).write_metrics(json{{"step", steps},
                                           {"final_loss", finite_or_null(result.final_loss)},
                                           {"val_loss", finite_or_null(result.val_loss)},
                                           {"parameters", result.parameters},
                                           {"train_frames", result.train_frames},
                                           {"val_frames", result.val_frames}});
}

}  // namespace

ControllerTrainResult train_controller(ControllerRunInfo info, const std::vector<ControllerClip>& clips,
                                       const fs::path& dir, bool resume, const train::Reporting& reporting) {
  auto& cfg = info.config;
  cfg.features.validate("controller features");
  const auto& opt = cfg.train;
  opt.validate();
  if (!(info.fps > 0)) throw Error("controller training needs the frame rate of its clips");

  resolve_layout(info, clips);
  const auto& L = info.layout;
  ControllerData data = controller_data(info, clips);
  const Matrices& train_m = data.train;
  const Matrices& val_m = data.val;
  fs::create_directories(dir);
  torch::manual_seed(opt.seed);
  ControllerNet net(cfg.net);
  net->set_statistics(train_m.input.mean(0), train_m.input.std(0, false), train_m.gating.mean(0),
                      train_m.gating.std(0, false), train_m.output.mean(0), train_m.output.std(0, false));
  // As stored (stds floored), so that a resume compares like with like.
  const auto fresh = buffer_copies(*net);
  torch::optim::AdamW optimizer(net->parameters(),
                                torch::optim::AdamWOptions(opt.lr).weight_decay(opt.weight_decay).betas({0.9, 0.999}));
  train::DriverOptions driver = train::driver_options_for(opt, opt.val_every, "train-controller", "controller training",
                                                          dir / train::run_files::kCheckpoint, dir / train::run_files::kLog);
  driver.reporting = reporting;
  driver.model_config = cfg.net;
  const int64_t first_step = train::open_run_state(driver, *net, optimizer, torch::kCPU, resume);
  if (resume) check_same_features(driver.checkpoint.string(), *net, fresh);
  const bool writer = train::writes_run_files(driver);
  // On resume too: a resumed run records an extended step count.
  if (writer) save_controller_run_info(dir, info);
  if (!resume && writer) save_start_states(dir / kStartsFile, data.starts);

  ControllerTrainResult result;
  result.parameters = net->parameter_count();
  result.train_frames = train_m.frames();
  result.val_frames = val_m.frames();
  if (writer) reporting.say(format_text(
               "%s, %lld experts, gating on %s (%lld values), %lld parameters, "
               "%lld train / %lld val frames at %g fps, %s",
               cfg.preset.c_str(), static_cast<long long>(cfg.net.experts),
               info.phase == PhaseSource::None ? "joint velocities" : (std::string(phase_source_name(info.phase)) + " phases").c_str(),
               static_cast<long long>(L.gating_dim()), static_cast<long long>(result.parameters),
               static_cast<long long>(result.train_frames), static_cast<long long>(result.val_frames), info.fps,
               first_step > 0 ? ("resuming at step " + std::to_string(first_step)).c_str() : "from scratch"));

  const torch::Tensor val_rows = val_m.frames() > 0 ? spread_rows(val_m.frames(), opt.val_frames) : torch::Tensor();
  const train::CosineSchedule schedule{opt.lr, opt.min_lr, opt.warmup_steps, opt.steps};
  double val_loss = std::nan("");
  train::DriverHooks hooks;
  hooks.learning_rate = [&](int64_t step) { return schedule.at(step); };
  hooks.step = [&](int64_t, std::mt19937_64& rng) {
    return train::StepResult{batch_loss(net, train_m, opt.batch_size, rng)};
  };
  if (val_rows.defined()) {
    hooks.validate = [&](int64_t) {
      val_loss = mean_loss(net, val_m, val_rows);
      return json{{"val_loss", val_loss}};
    };
  }
  const train::DriverResult run = train::run_steps(driver, hooks, *net, optimizer, first_step);
  result.first_step = run.first_step;
  result.steps_done = run.steps_done;
  result.final_loss = run.recent_loss;
  if (!writer) return result;  // the primary scores and writes the run
  if (val_rows.defined() && std::isnan(val_loss)) val_loss = mean_loss(net, val_m, val_rows);
  result.val_loss = val_loss;
  write_metrics(dir, opt.steps, result);
  return result;
}

TrainedController load_trained_controller(const fs::path& dir) {
  TrainedController t;
  t.dir = dir;
  t.info = load_controller_run_info(dir);
  const fs::path starts = dir / kStartsFile;
  if (!train::RunFolder(dir).has_checkpoint()) throw Error(dir.string() + ": no checkpoint.pt (training never saved one)");
  t.net = ControllerNet(t.info.config.net);
  t.step = train::load_inference_weights(dir / train::run_files::kCheckpoint, *t.net, torch::kCPU, json(t.info.config.net));
  t.net->eval();
  try {
    auto j = json::parse(read_file(starts));
    for (const auto& [name, s] : j.items()) {
      StartState st;
      st.clip = s.at("clip").get<std::string>();
      st.frame = s.at("frame").get<int64_t>();
      st.pose = from_vector(s.at("pose").get<std::vector<double>>());
      st.trajectory = from_vector(s.at("trajectory").get<std::vector<double>>());
      if (!s.at("phase").is_null()) st.phase = from_vector(s.at("phase").get<std::vector<double>>());
      if (st.pose.numel() != t.info.layout.pose_dim() || st.trajectory.numel() != t.info.layout.trajectory_dim() ||
          (t.info.layout.phase_dim > 0 && (!st.phase.defined() || st.phase.numel() != t.info.layout.phase_dim))) {
        throw InputError(starts.string(), 0, "start state '" + name + "' does not match the run's layout");
      }
      t.starts[name] = st;
    }
  } catch (const json::exception& e) {
    throw InputError(starts.string(), 0, std::string("malformed start states: ") + e.what());
  }
  if (t.starts.empty()) throw InputError(starts.string(), 0, "no start state");
  return t;
}

}  // namespace funphase::control
