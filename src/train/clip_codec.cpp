#include "funphase/train/clip_codec.h"

#include <algorithm>
#include <cmath>

#include <nlohmann/json.hpp>
#include <torch/torch.h>

#include "funphase/core/error.h"
#include "funphase/runtime/tensor_values.h"
#include "funphase/data/canonical.h"
#include "funphase/data/resample.h"
#include "funphase/motion/kinematics.h"
#include "funphase/motion/rotation.h"
#include "prepared_clip.h"

namespace funphase::train {
using nlohmann::json;

namespace {

// A clip at the model's frame rate with what windowing needs, and which of
// the run's skeletons it is on.
struct Prepared : PreparedClip {
  int64_t skeleton = 0;
};

Prepared prepare(TrainedModel& trained, const data::Clip& clip) {
  Prepared p;
  // Resampling keeps the skeleton: an unknown one is refused before any work.
  p.skeleton = skeleton_for(trained, clip.skeleton, clip.source.empty() ? clip.name : clip.source);
  static_cast<PreparedClip&>(p) = prepare_clip(clip, model_fps(trained, clip), trained.meta.stats);
  return p;
}

struct CanonicalWindow {
  torch::Tensor rot6d, root_normalized, times;  // [n,J,6], [n,3], [n]
  double yaw, origin_x, origin_z;
};

// Frames `idx` of the prepared clip in their canonical frame, model units.
CanonicalWindow canonical_window(const Prepared& p, const torch::Tensor& idx) {
  auto c = data::canonicalize(p.clip.rotations.index_select(0, idx), p.clip.root_positions.index_select(0, idx),
                              p.positions.index_select(0, idx), p.facing);
  CanonicalWindow w;
  w.rot6d = motion::matrix_to_6d(motion::quat_to_matrix(c.rotations));
  w.root_normalized = (c.root_positions - p.root.mean) / p.root.std;
  w.times = torch::arange(idx.size(0), torch::kFloat32) / static_cast<float>(p.clip.fps);
  w.yaw = c.yaw;
  w.origin_x = c.origin_x;
  w.origin_z = c.origin_z;
  return w;
}

// Encodes windows (stacked, equal lengths) on the model's device.
nn::EncodeResult encode_windows(TrainedModel& trained, const std::vector<CanonicalWindow>& windows,
                                const torch::Tensor& times, int64_t skeleton, const torch::Tensor& rows) {
  std::vector<torch::Tensor> rot, root;
  for (const auto& w : windows) {
    rot.push_back(rows.defined() ? w.rot6d.index_select(0, rows) : w.rot6d);
    root.push_back(rows.defined() ? w.root_normalized.index_select(0, rows) : w.root_normalized);
  }
  const auto B = static_cast<int64_t>(windows.size());
  const auto& codes = trained.skeletons[static_cast<size_t>(skeleton)].codes;
  nn::MotionInput in;
  in.rot6d = torch::stack(rot).to(trained.device);
  in.root = torch::stack(root).to(trained.device);
  in.times = times.unsqueeze(0).expand({B, times.size(0)}).to(trained.device);
  in.joint_codes = codes.unsqueeze(0).expand({B, codes.size(0), codes.size(1)}).to(trained.device);
  in.joint_mask = torch::ones({B, codes.size(0)}, torch::TensorOptions().dtype(torch::kBool).device(trained.device));
  return trained.model->encode(in);
}

torch::Tensor yaw_matrix(double yaw) { return motion::rotation_about_y(torch::tensor(yaw, torch::kFloat32)); }

}  // namespace

WindowBlend::WindowBlend(int64_t frames, int64_t joints, double span, double edge)
    : rot_(torch::zeros({frames, joints, 6})),
      root_(torch::zeros({frames, 3})),
      weight_(torch::zeros({frames})),
      span_(span),
      edge_(edge) {}

void WindowBlend::add(const torch::Tensor& frames, const torch::Tensor& u, torch::Tensor rot6d, torch::Tensor root,
                      double yaw, double origin_x, double origin_z, bool root_joint) {
  auto turn = yaw_matrix(yaw);
  root = torch::matmul(root, turn.transpose(0, 1)) + torch::tensor({origin_x, 0.0, origin_z}, torch::kFloat32);
  if (root_joint) {  // the root's rotation back to world space
    rot6d = rot6d.clone();
    auto r0 = motion::sixd_to_matrix(rot6d.select(1, 0));
    rot6d.select(1, 0).copy_(motion::matrix_to_6d(torch::matmul(turn, r0)));
  }
  auto weight = (0.5 - 0.5 * torch::cos(2 * M_PI * (u + edge_) / (span_ + 2 * edge_))).to(torch::kFloat32);
  rot_.index_add_(0, frames, rot6d * weight.view({-1, 1, 1}));
  root_.index_add_(0, frames, root * weight.view({-1, 1}));
  weight_.index_add_(0, frames, weight);
}

torch::Tensor WindowBlend::rot6d() const { return rot_ / weight_.clamp_min(1e-12).view({-1, 1, 1}); }

torch::Tensor WindowBlend::root() const { return root_ / weight_.clamp_min(1e-12).view({-1, 1}); }

std::vector<int64_t> overlapping_window_starts(int64_t frames, int64_t window) {
  if (frames <= window) return {0};
  std::vector<int64_t> starts;
  const int64_t hop = std::max<int64_t>(1, window / 2);
  for (int64_t s = 0; s + window <= frames; s += hop) starts.push_back(s);
  if (starts.back() + window < frames) starts.push_back(frames - window);
  return starts;
}

double model_fps(const TrainedModel& trained, const data::Clip& clip) {
  return trained.meta.options.fps > 0 ? trained.meta.options.fps : clip.fps;
}

ClipCode encode_clip(TrainedModel& trained, const data::Clip& clip, int64_t keyframe_every) {
  torch::NoGradGuard no_grad;
  if (keyframe_every < 1) throw Error("keyframe distance must be >= 1, got " + std::to_string(keyframe_every));
  Prepared p = prepare(trained, clip);
  ClipCode code;
  code.fps = p.clip.fps;
  code.frames = p.clip.num_frames();
  code.window_frames = std::min<int64_t>(trained.meta.options.window_frames, code.frames);
  code.skeleton = p.skeleton;
  for (int64_t start : overlapping_window_starts(code.frames, code.window_frames)) {
    auto idx = torch::arange(start, start + code.window_frames, torch::kInt64);
    auto w = canonical_window(p, idx);
    torch::Tensor rows;
    if (keyframe_every > 1) {
      std::vector<int64_t> keep;
      for (int64_t k = 0; k < code.window_frames; ++k) {
        if ((start + k) % keyframe_every == 0 || k == code.window_frames - 1) keep.push_back(k);
      }
      rows = torch::tensor(keep, torch::kInt64);
    }
    auto times = rows.defined() ? w.times.index_select(0, rows) : w.times;
    auto enc = encode_windows(trained, {w}, times, p.skeleton, rows);
    WindowCode wc;
    wc.start_frame = start;
    wc.yaw = w.yaw;
    wc.origin_x = w.origin_x;
    wc.origin_z = w.origin_z;
    wc.latent = enc.decoder_latent[0].cpu();
    if (enc.params) {
      wc.shift = enc.params->shift[0].cpu();
      wc.amplitude = enc.params->amplitude[0].cpu();
      wc.frequency = enc.params->frequency[0].cpu();
      wc.offset = enc.params->offset[0].cpu();
    }
    code.windows.push_back(std::move(wc));
  }
  return code;
}

namespace {

// How many frames decoding `code` at `fps` gives, for `joints` decoded
// joints. Checked in double before the conversion: a tiny code rate or a
// huge output rate must be an error, not an allocation or an overflow; the
// blend holds frames x joints poses, bounded as a resample is.
int64_t decoded_frame_count(const ClipCode& code, double fps, int64_t joints) {
  const double duration = (code.frames - 1) / code.fps;
  const double out_span = std::floor(duration * fps + 1e-6);
  if (!(out_span < static_cast<double>(data::kMaxResampledFrames))) {
    throw Error("decoding " + std::to_string(code.frames) + " frames at " + std::to_string(code.fps) + " fps to " +
                std::to_string(fps) + " fps gives over " + std::to_string(data::kMaxResampledFrames) + " frames");
  }
  const int64_t out_frames = static_cast<int64_t>(out_span) + 1;
  if (out_frames > data::kMaxResampledJointFrames / joints) {
    throw Error("decoding " + std::to_string(out_frames) + " frames of " + std::to_string(joints) +
                " joints is over the limit of " + std::to_string(data::kMaxResampledJointFrames) + " joint-frames");
  }
  return out_frames;
}

// The output frames k (of `out_frames` at `fps`) that a window starting at
// t0 s and lasting `span` s covers, and their times within it (clamped to
// [0, span]): k / fps within [t0, t0 + span], 1e-9 s either side. Only
// those frames are visited, not a scan of all of them per window.
void frames_in_window(double t0, double span, double fps, int64_t out_frames, std::vector<int64_t>& frames,
                      std::vector<float>& local) {
  const auto first_k = std::max<int64_t>(0, static_cast<int64_t>(std::floor((t0 - 1e-9) * fps)));
  const auto last_k = std::min<int64_t>(out_frames - 1, static_cast<int64_t>(std::ceil((t0 + span + 1e-9) * fps)));
  for (int64_t k = first_k; k <= last_k; ++k) {
    const double u = k / fps - t0;
    if (u >= -1e-9 && u <= span + 1e-9) {
      frames.push_back(k);
      local.push_back(static_cast<float>(std::clamp(u, 0.0, span)));
    }
  }
}

}  // namespace

data::Clip decode_clip(TrainedModel& trained, const ClipCode& code, const motion::Skeleton& skeleton, double fps,
                       const std::vector<int64_t>& joints, const data::Clip* fill) {
  torch::NoGradGuard no_grad;
  if (!(fps > 0)) throw Error("output frame rate must be > 0");
  if (code.windows.empty()) throw Error("nothing to decode: no windows");
  const int64_t J = skeleton.num_joints();
  std::vector<int64_t> decoded = joints;
  if (decoded.empty()) {
    for (int64_t j = 0; j < J; ++j) decoded.push_back(j);
  }
  for (int64_t j : decoded) {
    if (j < 0 || j >= J) throw Error("joint index " + std::to_string(j) + " outside the skeleton");
  }
  const int64_t out_frames = decoded_frame_count(code, fps, static_cast<int64_t>(decoded.size()));
  const double span = (code.window_frames - 1) / code.fps;
  const double edge = 1.0 / code.fps;  // keeps window edges at a small, non-zero weight

  auto joint_index = torch::tensor(decoded, torch::kInt64);
  const auto& codes = trained.skeletons[static_cast<size_t>(code.skeleton)].codes;
  auto query_codes = codes.index_select(0, joint_index).unsqueeze(0).to(trained.device);
  const auto root_norm = root_stats(trained.meta.stats, trained.skeletons[static_cast<size_t>(code.skeleton)].skeleton);

  WindowBlend blend(out_frames, static_cast<int64_t>(decoded.size()), span, edge);
  for (const auto& w : code.windows) {
    std::vector<int64_t> frames;
    std::vector<float> local;
    frames_in_window(w.start_frame / code.fps, span, fps, out_frames, frames, local);
    if (frames.empty()) continue;
    auto times = torch::tensor(local).unsqueeze(0).to(trained.device);
    torch::Tensor latent = w.latent.defined() ? w.latent.unsqueeze(0).to(trained.device)
                                              : trained.model->latent_from_params(
                                                    {w.shift.unsqueeze(0).to(trained.device),
                                                     w.amplitude.unsqueeze(0).to(trained.device),
                                                     w.frequency.unsqueeze(0).to(trained.device),
                                                     w.offset.unsqueeze(0).to(trained.device)});
    auto out = trained.model->decode(latent, {times, query_codes});
    auto rot6d = out.rot6d[0].cpu();                   // [Q, Jq, 6]
    auto root = out.root[0].cpu() * root_norm.std + root_norm.mean;       // [Q, 3] canonical cm
    blend.add(torch::tensor(frames, torch::kInt64), torch::tensor(local, torch::kFloat64), rot6d, root, w.yaw,
              w.origin_x, w.origin_z, /*root_joint=*/decoded.front() == 0);
  }
  auto rot6d = blend.rot6d();
  auto root = blend.root();

  data::Clip out;
  out.name = fill ? fill->name : "decoded";
  out.skeleton = skeleton;
  out.fps = fps;
  if (fill) {
    auto base = std::abs(fill->fps - fps) > 1e-9 ? data::resample(*fill, fps) : *fill;
    out.rotations = base.rotations.slice(0, 0, out_frames).clone();
    out.root_positions = base.root_positions.slice(0, 0, out_frames).clone();
    if (out.rotations.size(0) < out_frames) throw Error("fill clip is shorter than the decoded motion");
    out.labels = fill->labels;
  } else {
    out.rotations = torch::zeros({out_frames, J, 4});
    out.rotations.select(2, 0).fill_(1.0f);
    out.root_positions = torch::zeros({out_frames, 3});
  }
  out.rotations.index_copy_(1, joint_index, motion::matrix_to_quat(motion::sixd_to_matrix(rot6d)));
  if (decoded.front() == 0 || !fill) out.root_positions = root;
  return out;
}

PhaseTrack phase_track(TrainedModel& trained, const data::Clip& clip, int64_t batch_windows) {
  torch::NoGradGuard no_grad;
  if (!trained.config.model.use_phase) {
    throw Error(trained.dir.string() + ": a Function AE run has no phase manifold (train with use_phase)");
  }
  Prepared p = prepare(trained, clip);
  const int64_t T = p.clip.num_frames();
  const int64_t W = std::min<int64_t>(trained.meta.options.window_frames, T);
  std::vector<torch::Tensor> shift, amplitude, frequency, offset;
  for (int64_t first = 0; first < T; first += batch_windows) {
    std::vector<CanonicalWindow> windows;
    for (int64_t t = first; t < std::min(T, first + batch_windows); ++t) {
      auto idx = (torch::arange(W, torch::kInt64) + (t - W / 2)).clamp(0, T - 1);
      windows.push_back(canonical_window(p, idx));
    }
    auto enc = encode_windows(trained, windows, windows.front().times, p.skeleton, {});
    const auto& params = *enc.params;
    shift.push_back(params.shift.cpu());
    amplitude.push_back(params.amplitude.cpu());
    frequency.push_back(params.frequency.cpu());
    offset.push_back(params.offset.cpu());
  }
  PhaseTrack track;
  track.fps = p.clip.fps;
  track.shift = torch::cat(shift, 0);
  track.amplitude = torch::cat(amplitude, 0);
  track.frequency = torch::cat(frequency, 0);
  track.offset = torch::cat(offset, 0);
  return track;
}

torch::Tensor phase_manifold(TrainedModel& trained, const data::Clip& clip, int64_t batch_windows) {
  PhaseTrack track = phase_track(trained, clip, batch_windows);
  auto angle = 2 * M_PI * track.shift;
  auto sin = track.amplitude * torch::sin(angle), cos = track.amplitude * torch::cos(angle);
  return torch::stack({sin, cos}, -1).flatten(1);  // [T, 2C]: sin_0, cos_0, sin_1, ...
}

}  // namespace funphase::train
