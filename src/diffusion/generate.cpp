#include "funphase/diffusion/generate.h"

#include <algorithm>
#include <cmath>

#include <nlohmann/json.hpp>
#include <torch/torch.h>

#include "funphase/core/error.h"
#include "funphase/data/canonical.h"
#include "funphase/data/resample.h"
#include "funphase/motion/kinematics.h"
#include "funphase/motion/rotation.h"
#include "funphase/train/checkpoint.h"
#include "funphase/train/training_loop.h"
#include "state.h"

namespace funphase::diffusion {
namespace fs = std::filesystem;

std::string DiffusionRun::variant() const {
  if (!ae.config.model.use_phase) return "Function Diffusion";
  return phase_transform() ? "FunPhase Diffusion" : "FunPhase Diffusion (no phase transform)";
}

double DiffusionRun::fps() const {
  if (ae.meta.options.fps > 0) return ae.meta.options.fps;
  throw Error(ae.dir.string() + ": the autoencoder run kept each clip's own frame rate; generation needs a fixed one "
                                "(train the autoencoder with --fps)");
}

int64_t DiffusionRun::window_frames() const { return ae.meta.options.window_frames; }

DiffusionRun load_diffusion_run(const fs::path& dir, torch::Device device) {
  DiffusionRun run;
  run.dir = dir;
  run.config = load_diffusion_run_config(dir);
  const train::RunFolder folder(dir);
  if (!folder.has_checkpoint()) throw Error(dir.string() + ": checkpoint not found (" + folder.checkpoint_path().string() + ")");
  run.ae = train::load_trained_model(run.config.ae_run, device);
  run.stats = load_latent_stats(dir);
  const auto& mc = run.config.diffusion.model;
  if (run.stats.mean.size(0) != mc.tokens || run.stats.mean.size(1) != mc.token_dim ||
      run.ae.config.model.channels != mc.tokens) {
    throw Error(dir.string() + ": latent statistics / autoencoder do not match the diffusion model's " +
                std::to_string(mc.tokens) + " x " + std::to_string(mc.token_dim) + " tokens");
  }
  detail::DiffusionState state(mc);
  state->to(device);
  run.step = train::load_inference_weights(folder.checkpoint_path(), *state, device, nlohmann::json(mc));
  run.model = state->ema;
  run.model->eval();
  const auto& opt = run.config.diffusion.train;
  run.schedule = NoiseSchedule(opt.timesteps, opt.beta_min, opt.beta_max);
  run.device = device;
  return run;
}

int64_t style_index(const DiffusionRun& run, const std::string& style) {
  const auto& names = run.styles();
  auto it = std::find(names.begin(), names.end(), style);
  if (it != names.end()) return it - names.begin();
  std::string known;
  for (const auto& n : names) known += (known.empty() ? "" : ", ") + n;
  throw Error("unknown style '" + style + "' (known: " + (known.empty() ? "none: the run is unconditional" : known) + ")");
}

torch::Tensor sample_tokens(DiffusionRun& run, int64_t count, int64_t class_index, const torch::Tensor& context,
                            const SamplingOptions& sampling) {
  torch::NoGradGuard no_grad;
  const auto& mc = run.config.diffusion.model;
  if (count < 1) throw Error("count must be >= 1");
  if (class_index < 0 || class_index > mc.classes) throw Error("class index outside 0.." + std::to_string(mc.classes));
  if (!(sampling.eta >= 0)) throw Error("--eta must be >= 0");
  if (!std::isfinite(sampling.guidance)) throw Error("--guidance must be finite");
  ddim_timesteps(run.schedule.timesteps(), sampling.steps);  // validates the step count
  std::vector<torch::Tensor> rows;
  for (int64_t i = 0; i < count; ++i) {
    auto rng = train::step_rng(sampling.seed, i);
    rows.push_back(randn(rng, {mc.tokens, mc.token_dim}));
  }
  auto noise = torch::stack(rows).to(run.device);
  auto ctx = context.defined() ? context.to(run.device, torch::kFloat32) : torch::Tensor();
  const bool guided = sampling.guidance != 1.0 && class_index != mc.classes;
  auto cls = torch::full({count}, class_index, torch::kInt64).to(run.device);
  auto null_cls = torch::full({count}, mc.classes, torch::kInt64).to(run.device);
  VelocityFn velocity = [&](const torch::Tensor& z, int64_t t) {
    if (!guided) return run.model->forward(z, torch::full({count}, t, torch::kInt64).to(run.device), cls, ctx);
    auto both = run.model->forward(torch::cat({z, z}), torch::full({2 * count}, t, torch::kInt64).to(run.device),
                                   torch::cat({cls, null_cls}), ctx.defined() ? torch::cat({ctx, ctx}) : ctx);
    auto v_cond = both.slice(0, 0, count), v_uncond = both.slice(0, count);
    return v_uncond + sampling.guidance * (v_cond - v_uncond);
  };
  std::mt19937_64 fresh(sampling.seed ^ 0x5DEECE66DULL);
  return ddim_sample(run.schedule, velocity, noise, sampling.steps, sampling.eta, fresh).cpu();
}

train::WindowCode tokens_to_window(const DiffusionRun& run, const torch::Tensor& tokens, int64_t start_frame,
                                   double yaw, double origin_x, double origin_z) {
  torch::NoGradGuard no_grad;
  train::WindowCode wc;
  wc.start_frame = start_frame;
  wc.yaw = yaw;
  wc.origin_x = origin_x;
  wc.origin_z = origin_z;
  auto raw = run.stats.destandardize(tokens.cpu().to(torch::kFloat32));
  if (run.ae.config.model.use_phase) {
    auto p = tokens_to_params(raw, max_frequency(run.ae.config.model.latent_length), run.phase_transform());
    wc.shift = p.shift;
    wc.amplitude = p.amplitude;
    wc.frequency = p.frequency;
    wc.offset = p.offset;
    auto& model = const_cast<train::TrainedModel&>(run.ae).model;
    wc.latent = model
                    ->latent_from_params({p.shift.unsqueeze(0).to(run.ae.device), p.amplitude.unsqueeze(0).to(run.ae.device),
                                          p.frequency.unsqueeze(0).to(run.ae.device), p.offset.unsqueeze(0).to(run.ae.device)})[0]
                    .cpu();
  } else {
    wc.latent = raw;
  }
  return wc;
}

namespace {

// A clip at the model's rate with its global positions.
struct Source {
  data::Clip clip;
  torch::Tensor positions;  // [T, J, 3]
  data::FacingJoints facing;
  int64_t skeleton = 0;
};

Source prepare(const DiffusionRun& run, const data::Clip& clip, const std::string& what) {
  Source s;
  const double fps = run.fps();
  s.clip = std::abs(clip.fps - fps) > 1e-9 ? data::resample(clip, fps) : clip;
  s.skeleton = train::match_skeleton(run.ae, s.clip.skeleton, clip.source.empty() ? what : clip.source);
  s.positions = motion::forward_kinematics(motion::quat_to_matrix(s.clip.rotations), s.clip.root_positions,
                                           s.clip.skeleton)
                    .positions;
  s.facing = data::find_facing_joints(s.clip.skeleton);
  return s;
}

struct View {
  torch::Tensor rot6d, root, times;  // [L, Jk, 6], [L, 3] normalised, [L]
  double yaw = 0, origin_x = 0, origin_z = 0;
};

// Frames [start, start + length) of `s` in the canonical frame of `start`,
// joints `joints` (all when empty).
View view_of(const DiffusionRun& run, const Source& s, int64_t start, int64_t length, const std::vector<int64_t>& joints) {
  auto idx = torch::arange(start, start + length, torch::kInt64);
  auto c = data::canonicalize(s.clip.rotations.index_select(0, idx), s.clip.root_positions.index_select(0, idx),
                              s.positions.index_select(0, idx), s.facing);
  auto root = train::root_stats(run.ae.meta.stats, s.clip.skeleton);
  View v;
  v.rot6d = motion::matrix_to_6d(motion::quat_to_matrix(c.rotations));
  if (!joints.empty()) v.rot6d = v.rot6d.index_select(1, torch::tensor(joints, torch::kInt64));
  v.root = (c.root_positions - root.mean) / root.std;
  v.times = torch::arange(length, torch::kFloat32) / static_cast<float>(s.clip.fps);
  v.yaw = c.yaw;
  v.origin_x = c.origin_x;
  v.origin_z = c.origin_z;
  return v;
}

// Standardised context tokens [n, C, D] of views of equal shape.
torch::Tensor encode_views(DiffusionRun& run, const std::vector<View>& views, int64_t skeleton,
                           const std::vector<int64_t>& joints) {
  torch::NoGradGuard no_grad;
  std::vector<torch::Tensor> rot, root, times;
  for (const auto& v : views) {
    rot.push_back(v.rot6d);
    root.push_back(v.root);
    times.push_back(v.times);
  }
  const auto n = static_cast<int64_t>(views.size());
  auto codes = run.ae.skeletons[static_cast<size_t>(skeleton)].codes;
  if (!joints.empty()) codes = codes.index_select(0, torch::tensor(joints, torch::kInt64));
  const auto dev = run.ae.device;
  nn::MotionInput in;
  in.rot6d = torch::stack(rot).to(dev);
  in.root = torch::stack(root).to(dev);
  in.times = torch::stack(times).to(dev);
  in.joint_codes = codes.unsqueeze(0).expand({n, codes.size(0), codes.size(1)}).contiguous().to(dev);
  in.joint_mask = torch::ones({n, codes.size(0)}, torch::TensorOptions().dtype(torch::kBool).device(dev));
  run.ae.model->eval();
  auto enc = run.ae.model->encode(in);
  auto tokens = encoding_tokens(enc, max_frequency(run.ae.config.model.latent_length), run.phase_transform());
  return run.stats.standardize(tokens.cpu().to(torch::kFloat32));
}

uint64_t window_seed(uint64_t seed, size_t window) { return seed + 0x9E3779B97F4A7C15ULL * window; }

void check_request(const DiffusionRun& run, const GenerateRequest& request) {
  if (request.count < 1) throw Error("--count must be >= 1");
  if (!(request.seconds >= 0)) throw Error("--seconds must be >= 0");
  if (!(request.fps >= 0)) throw Error("--fps must be > 0");
  if (request.keyframes && request.complete) throw Error("give either keyframes or a body to complete, not both");
  if (!request.skeleton.empty() && (request.keyframes || request.complete)) {
    throw Error("--skeleton is for free generation: keyframes and completion use their input's skeleton");
  }
  ddim_timesteps(run.schedule.timesteps(), request.sampling.steps);
}

// One generate() call: the request and the motions it builds window by window.
struct Generation {
  DiffusionRun& run;
  const GenerateRequest& request;
  int64_t cls;            // class index (the null class when unconditional)
  int64_t skeleton;       // index into run.ae.skeletons free generation decodes on
  double fps;             // the model's frame rate
  int64_t window_frames;  // the model's window
  double out_fps;
  std::vector<GeneratedMotion> out;
  std::vector<std::vector<torch::Tensor>> tokens;  // per motion, the sampled tokens of each window
};

SamplingOptions sampling_for(const Generation& g, size_t window) {
  SamplingOptions s = g.request.sampling;
  s.seed = window_seed(g.request.sampling.seed, window);
  return s;
}

// Window tokens z [C, D] of motion i, starting at frame `start` of a
// canonical frame (yaw, origin) in the world.
void append_window(Generation& g, int64_t i, const torch::Tensor& z, int64_t start, double yaw, double origin_x,
                   double origin_z) {
  g.tokens[static_cast<size_t>(i)].push_back(z);
  g.out[static_cast<size_t>(i)].code.windows.push_back(tokens_to_window(g.run, z, start, yaw, origin_x, origin_z));
}

void set_code_layout(Generation& g, int64_t frames, int64_t window_frames, int64_t skeleton) {
  for (auto& m : g.out) {
    m.code.fps = g.fps;
    m.code.frames = frames;
    m.code.window_frames = window_frames;
    m.code.skeleton = skeleton;
  }
}

// Decodes every motion's windows into its clip on `skeleton` at the output
// rate (`joints` and `fill` as in train::decode_clip) and names it.
std::vector<GeneratedMotion> finish(Generation& g, const motion::Skeleton& skeleton, const std::vector<int64_t>& joints,
                                    const data::Clip* fill) {
  const auto& request = g.request;
  for (int64_t i = 0; i < request.count; ++i) {
    auto& m = g.out[static_cast<size_t>(i)];
    m.tokens = torch::stack(g.tokens[static_cast<size_t>(i)]);
    m.clip = train::decode_clip(g.run.ae, m.code, skeleton, g.out_fps, joints, fill);
    const std::string& cls = request.style.empty() ? request.skeleton : request.style;
    m.clip.name = (cls.empty() ? std::string("generated") : cls) + "_" + std::to_string(i);
    m.clip.source.clear();
    if (g.cls != g.run.config.diffusion.model.classes) {
      m.clip.labels[g.run.config.diffusion.train.label_kind] = g.run.styles()[static_cast<size_t>(g.cls)];
    }
  }
  return std::move(g.out);
}

// Body completion keeps every joint of the input but the listed ones.
std::vector<int64_t> kept_joints(const GenerateRequest& request, int64_t J) {
  if (request.joints.empty()) throw Error("list the joints to generate (--joints)");
  std::vector<bool> generated(static_cast<size_t>(J), false);
  for (int64_t j : request.joints) {
    if (j < 0 || j >= J) throw Error("joint index " + std::to_string(j) + " outside the skeleton");
    generated[static_cast<size_t>(j)] = true;
  }
  std::vector<int64_t> kept;
  for (int64_t j = 0; j < J; ++j) {
    if (!generated[static_cast<size_t>(j)]) kept.push_back(j);
  }
  if (kept.empty()) throw Error("every joint is listed: nothing is kept to complete (generate without --complete)");
  return kept;
}

// Reduces the view of the window at `start` (`length` frames) to its
// keyframes: the input frames at multiples of `every`, and its last frame.
void keep_keyframe_rows(View& v, int64_t start, int64_t length, int64_t every) {
  std::vector<int64_t> rows;
  for (int64_t f = 0; f < length; ++f) {
    if ((start + f) % every == 0 || f == length - 1) rows.push_back(f);
  }
  auto idx = torch::tensor(rows, torch::kInt64);
  v.rot6d = v.rot6d.index_select(0, idx);
  v.root = v.root.index_select(0, idx);
  v.times = v.times.index_select(0, idx);
}

// Generation conditioned on an input motion (its keyframes, or its kept
// joints), window by window over the input's length.
std::vector<GeneratedMotion> generate_conditioned(Generation& g) {
  const auto& request = g.request;
  const bool keyframes = request.keyframes != nullptr;
  const data::Clip& input = keyframes ? *request.keyframes : *request.complete;
  if (keyframes && request.keyframe_every < 1) throw Error("--every must be >= 1");
  Source src = prepare(g.run, input, keyframes ? "keyframes" : "completion input");
  const int64_t T = src.clip.num_frames();
  const int64_t Wc = std::min(g.window_frames, T);
  if (T < 2) throw Error("the input motion needs at least 2 frames at " + std::to_string(g.fps) + " fps");
  const std::vector<int64_t> kept = keyframes ? std::vector<int64_t>{} : kept_joints(request, src.clip.num_joints());
  const auto starts = train::overlapping_window_starts(T, Wc);
  for (size_t k = 0; k < starts.size(); ++k) {
    View v = view_of(g.run, src, starts[k], Wc, kept);
    if (keyframes) keep_keyframe_rows(v, starts[k], Wc, request.keyframe_every);
    auto context = encode_views(g.run, {v}, src.skeleton, kept).expand({request.count, -1, -1}).contiguous();
    auto z = sample_tokens(g.run, request.count, g.cls, context, sampling_for(g, k));
    for (int64_t i = 0; i < request.count; ++i) append_window(g, i, z[i], starts[k], v.yaw, v.origin_x, v.origin_z);
  }
  set_code_layout(g, T, Wc, src.skeleton);
  if (keyframes) return finish(g, input.skeleton, {}, nullptr);
  return finish(g, input.skeleton, request.joints, &input);
}

// The overlap of window k with what motion i has so far, decoded from the
// last two windows (the only ones covering it), in window k's canonical frame.
View overlap_view(Generation& g, int64_t i, const std::vector<int64_t>& starts, size_t k) {
  const int64_t skeleton = g.skeleton;
  const auto& skel = g.run.ae.skeletons[static_cast<size_t>(skeleton)].skeleton;
  const int64_t end = starts[k - 1] + g.window_frames;
  const int64_t base = starts[k >= 2 ? k - 2 : 0];
  train::ClipCode part;
  part.fps = g.fps;
  part.window_frames = g.window_frames;
  part.skeleton = skeleton;
  part.frames = end - base;
  for (size_t w = (k >= 2 ? k - 2 : 0); w < k; ++w) {
    auto wc = g.out[static_cast<size_t>(i)].code.windows[w];
    wc.start_frame -= base;
    part.windows.push_back(wc);
  }
  Source s;
  s.clip = train::decode_clip(g.run.ae, part, skel, g.fps);
  s.positions =
      motion::forward_kinematics(motion::quat_to_matrix(s.clip.rotations), s.clip.root_positions, s.clip.skeleton)
          .positions;
  s.facing = data::find_facing_joints(skel);
  s.skeleton = skeleton;
  return view_of(g.run, s, starts[k] - base, end - starts[k], {});
}

// Free generation, window by window.
std::vector<GeneratedMotion> generate_free(Generation& g) {
  const auto& request = g.request;
  const int64_t W = g.window_frames;
  const int64_t frames = request.seconds > 0 ? std::max<int64_t>(2, std::llround(request.seconds * g.fps)) : W;
  const auto starts = train::overlapping_window_starts(frames, W);
  const int64_t skeleton = g.skeleton;
  set_code_layout(g, frames, W, skeleton);
  for (size_t k = 0; k < starts.size(); ++k) {
    torch::Tensor context;
    std::vector<View> views;
    if (k > 0) {
      for (int64_t i = 0; i < request.count; ++i) views.push_back(overlap_view(g, i, starts, k));
      context = encode_views(g.run, views, skeleton, {});
    }
    auto z = sample_tokens(g.run, request.count, g.cls, context, sampling_for(g, k));
    for (int64_t i = 0; i < request.count; ++i) {
      double yaw = 0, ox = 0, oz = 0;
      if (k > 0) {
        yaw = views[static_cast<size_t>(i)].yaw;
        ox = views[static_cast<size_t>(i)].origin_x;
        oz = views[static_cast<size_t>(i)].origin_z;
      }
      append_window(g, i, z[i], starts[k], yaw, ox, oz);
    }
  }
  return finish(g, g.run.ae.skeletons[static_cast<size_t>(skeleton)].skeleton, {}, nullptr);
}

// The class and the body of a request. A skeleton-conditioned run's class is
// the skeleton, named by either field.
std::pair<int64_t, int64_t> class_and_skeleton(const DiffusionRun& run, const GenerateRequest& request) {
  std::string cls = request.style, body = request.skeleton;
  if (run.config.diffusion.train.label_kind == kSkeletonLabel) {
    if (!cls.empty() && !body.empty() && cls != body) {
      throw Error("this run is conditioned on the skeleton: --style '" + cls + "' and --skeleton '" + body +
                  "' name two (give --skeleton alone)");
    }
    if (cls.empty()) cls = body;
    if (body.empty()) body = cls;
  }
  // The body is looked up first: its error lists the skeletons (the classes
  // of a skeleton-conditioned run). Keyframes and completion use the input's.
  const bool from_input = request.keyframes || request.complete;
  const int64_t body_index = body.empty() || from_input ? 0 : train::skeleton_named(run.ae, body);
  const int64_t class_index = cls.empty() ? run.config.diffusion.model.classes : style_index(run, cls);
  return {class_index, body_index};
}

}  // namespace

std::vector<GeneratedMotion> generate(DiffusionRun& run, const GenerateRequest& request) {
  torch::NoGradGuard no_grad;
  check_request(run, request);
  const auto [cls, skeleton] = class_and_skeleton(run, request);
  const double fps = run.fps();
  const auto motions = static_cast<size_t>(request.count);
  Generation g{run,
               request,
               cls,
               skeleton,
               fps,
               run.window_frames(),
               request.fps > 0 ? request.fps : fps,
               std::vector<GeneratedMotion>(motions),
               std::vector<std::vector<torch::Tensor>>(motions)};
  if (request.keyframes || request.complete) return generate_conditioned(g);
  return generate_free(g);
}

}  // namespace funphase::diffusion
