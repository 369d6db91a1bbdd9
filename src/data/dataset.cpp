#include "funphase/data/dataset.h"

#include <algorithm>
#include <cmath>
#include <iterator>
#include <map>
#include <optional>
#include <set>
#include <string>
#include <tuple>
#include <utility>

#include <torch/torch.h>

#include "funphase/core/error.h"
#include "funphase/data/resample.h"
#include "funphase/motion/kinematics.h"
#include "funphase/motion/rotation.h"

namespace funphase::data {

const char* split_name(Split split) {
  switch (split) {
    case Split::Train: return "train";
    case Split::Val: return "val";
    case Split::Test: return "test";
  }
  return "?";
}

void validate_dataset_options(const DatasetOptions& o) {
  if (!(o.fps >= 0) || !std::isfinite(o.fps)) throw Error("dataset options: fps must be >= 0 (0 = native)");
  if (o.window_frames < 2) throw Error("dataset options: window_frames must be >= 2");
  if (o.stride < 1) throw Error("dataset options: stride must be >= 1");
  if (!(o.val_fraction >= 0 && o.val_fraction < 1)) throw Error("dataset options: val_fraction must be in [0, 1)");
  if (!(o.test_fraction >= 0 && o.test_fraction < 1)) throw Error("dataset options: test_fraction must be in [0, 1)");
  if (o.val_fraction + o.test_fraction >= 1) throw Error("dataset options: val_fraction + test_fraction must be < 1");
}

namespace {

// Same offsets and the same name: one skeleton per actor of each source.
bool same_offsets(const motion::Skeleton& a, const motion::Skeleton& b) {
  return a.offsets == b.offsets && a.name == b.name;
}

// The mirror estimate of one topology (its actors share the rig's joint
// frames, so one map serves them all), summed over its train clips.
struct TopologyMirror {
  motion::Skeleton skeleton;  // its first train actor: the one whose bones choose the reflections
  std::optional<MirrorEstimate> estimate;
  std::string refusal;        // why it cannot be mirrored (no estimate then)
};

void add_to_mirror_estimate(std::vector<TopologyMirror>& mirrors, const motion::Skeleton& skeleton,
                            const torch::Tensor& local_rotations) {
  auto it = std::find_if(mirrors.begin(), mirrors.end(),
                         [&](const TopologyMirror& m) { return m.skeleton.same_topology(skeleton); });
  if (it == mirrors.end()) {
    TopologyMirror fresh{skeleton, std::nullopt, ""};
    try {
      fresh.estimate.emplace(mirror_partners(skeleton));
    } catch (const Error& e) {
      fresh.refusal = e.what();
    }
    mirrors.push_back(std::move(fresh));
    it = std::prev(mirrors.end());
  }
  if (it->estimate) it->estimate->add(local_rotations);
}

// Per skeleton: its topology's map (every actor's bones checked against it)
// or why there is none.
std::pair<std::vector<MirrorMap>, std::vector<std::string>> finish_mirror_maps(
    std::vector<TopologyMirror>& mirrors, const std::vector<motion::Skeleton>& skeletons) {
  std::vector<std::optional<MirrorMap>> finished(mirrors.size());
  std::vector<MirrorMap> maps(skeletons.size());
  std::vector<std::string> refusals(skeletons.size());
  for (size_t s = 0; s < skeletons.size(); ++s) {
    try {
      auto it = std::find_if(mirrors.begin(), mirrors.end(),
                             [&](const TopologyMirror& m) { return m.skeleton.same_topology(skeletons[s]); });
      if (it == mirrors.end())
        throw Error("skeleton '" + skeletons[s].name + "' has no train clips to estimate its mirror image from");
      if (!it->refusal.empty()) throw Error(it->refusal);
      auto& done = finished[static_cast<size_t>(it - mirrors.begin())];
      if (!done) {
        try {
          done = it->estimate->finish(it->skeleton);
        } catch (const Error& e) {
          it->refusal = e.what();
          throw;
        }
      }
      check_mirror_offsets(skeletons[s], *done);
      maps[s] = *done;
    } catch (const Error& e) {
      refusals[s] = e.what();
    }
  }
  return {maps, refusals};
}

}  // namespace

MotionDataset::MotionDataset(std::vector<Clip> clips, DatasetOptions options, const DatasetMeta* reuse)
    : options_(options), clips_(split_clips_in_time(std::move(clips), options)) {
  validate_dataset_options(options_);
  for (const auto& clip : clips_) validate_clip(clip);
  meta_.clip_count = static_cast<int64_t>(clips_.size());
  meta_.clip_fingerprint = clips_fingerprint(clips_);  // before resampling: the bytes as read
  for (auto& clip : clips_)
    if (options_.fps > 0 && clip.fps != options_.fps) clip = resample(clip, options_.fps);
  splits_ = split_clips(clips_, options_);

  std::vector<TopologyMirror> mirrors;  // summed over the train clips as they come
  for (size_t c = 0; c < clips_.size(); ++c) {
    const Clip& clip = clips_[c];
    int64_t index = -1;
    for (size_t s = 0; s < skeletons_.size(); ++s)
      if (skeletons_[s].same_topology(clip.skeleton) && same_offsets(skeletons_[s], clip.skeleton)) {
        index = static_cast<int64_t>(s);
        break;
      }
    if (index < 0) {
      index = static_cast<int64_t>(skeletons_.size());
      skeletons_.push_back(clip.skeleton);
    }
    clip_skeleton_.push_back(index);
    clip_facing_.push_back(find_facing_joints(clip.skeleton));
    torch::NoGradGuard no_grad;
    torch::Tensor local = motion::quat_to_matrix(clip.rotations);
    const auto fk = motion::forward_kinematics(local, clip.root_positions, clip.skeleton);
    positions_.push_back(fk.positions.contiguous());
    if (splits_[c] == Split::Train) {
      // The mirror estimate reads local rotations with the root's turned to face +Z in each frame.
      const torch::Tensor yaw = facing_yaw(facing_directions(fk.positions, clip.rotations.select(1, 0), clip_facing_.back()));
      local.select(1, 0).copy_(motion::rotation_about_y(-yaw).to(local.scalar_type()).matmul(local.select(1, 0)));
      add_to_mirror_estimate(mirrors, clip.skeleton, local);
    }
  }
  std::tie(mirrors_, mirror_refusals_) = finish_mirror_maps(mirrors, skeletons_);

  for (size_t c = 0; c < clips_.size(); ++c) {
    const int64_t frames = clips_[c].num_frames();
    auto& list = windows_[static_cast<int>(splits_[c])];
    for (int64_t start = 0; start + options_.window_frames <= frames; start += options_.stride)
      list.push_back({static_cast<int64_t>(c), start});
  }

  meta_.options = options_;
  if (reuse) {
    meta_.stats = reuse->stats;
    meta_.label_values = reuse->label_values;
  } else {
    std::map<std::string, std::set<std::string>> values;
    for (const auto& clip : clips_)
      for (const auto& [kind, value] : clip.labels) values[kind].insert(value);
    for (const auto& [kind, set] : values) meta_.label_values[kind].assign(set.begin(), set.end());
    compute_statistics();
  }
}

int64_t MotionDataset::max_joints() const {
  int64_t most = 0;
  for (const auto& s : skeletons_) most = std::max(most, s.num_joints());
  return most;
}

int64_t MotionDataset::label_index(const std::string& kind, const std::string& value) const {
  auto it = meta_.label_values.find(kind);
  if (it == meta_.label_values.end()) return -1;
  auto pos = std::lower_bound(it->second.begin(), it->second.end(), value);
  return pos != it->second.end() && *pos == value ? pos - it->second.begin() : -1;
}

WindowRef at_speed(const WindowRef& ref, double speed, int64_t clip_frames, int64_t window_frames) {
  if (!std::isfinite(speed) || speed <= 0.0) throw Error("at_speed: speed must be finite and > 0");
  WindowRef out = ref;
  const double last = static_cast<double>(clip_frames - 1);
  const double span = static_cast<double>(window_frames - 1);
  out.speed = window_frames > 1 ? std::min(speed, last / span) : speed;
  const double latest_start = std::floor(last - span * out.speed + 1e-9);
  out.start = std::clamp<int64_t>(ref.start, 0, std::max<int64_t>(0, static_cast<int64_t>(latest_start)));
  return out;
}

const MirrorMap& MotionDataset::mirror_map(int64_t skeleton) const {
  if (skeleton < 0 || skeleton >= static_cast<int64_t>(mirrors_.size()))
    throw Error("mirror_map: skeleton " + std::to_string(skeleton) + " is not in the dataset");
  if (!mirror_refusals_[skeleton].empty())
    throw Error("cannot mirror windows: " + mirror_refusals_[skeleton]);
  return mirrors_[skeleton];
}

void MotionDataset::check_window_ref(const WindowRef& ref) const {
  if (ref.clip < 0 || ref.clip >= static_cast<int64_t>(clips_.size()))
    throw Error("window: clip " + std::to_string(ref.clip) + " is not in the dataset of " +
                std::to_string(clips_.size()) + " clips");
  const Clip& clip = clips_[ref.clip];
  const int64_t frames = options_.window_frames;
  if (!std::isfinite(ref.speed) || ref.speed <= 0.0)
    throw Error("window: speed " + std::to_string(ref.speed) + " must be finite and > 0");
  const double last = static_cast<double>(ref.start) + static_cast<double>(frames - 1) * ref.speed;
  if (ref.start < 0 || last > static_cast<double>(clip.num_frames() - 1) + 1e-9)
    throw Error("window: frames [" + std::to_string(ref.start) + ", " + std::to_string(last) + "] are not inside clip '" +
                clip.name + "' of " + std::to_string(clip.num_frames()) + " frames");
  if (ref.mirrored) mirror_map(clip_skeleton_[ref.clip]);  // throws when this skeleton cannot be mirrored
}

Window MotionDataset::window(const WindowRef& ref) const { return std::move(windows_of({ref}).front()); }

std::vector<Window> MotionDataset::windows_of(const std::vector<WindowRef>& refs) const {
  for (const WindowRef& ref : refs) check_window_ref(ref);
  torch::NoGradGuard no_grad;
  std::vector<Window> out(refs.size());
  std::map<int64_t, std::vector<size_t>> by_skeleton;
  for (size_t i = 0; i < refs.size(); ++i) by_skeleton[clip_skeleton_[refs[i].clip]].push_back(i);
  for (const auto& [skeleton, members] : by_skeleton) build_windows(refs, members, out);
  return out;
}

void MotionDataset::build_windows(const std::vector<WindowRef>& refs, const std::vector<size_t>& members,
                                  std::vector<Window>& out) const {
  const int64_t frames = options_.window_frames, n = static_cast<int64_t>(members.size());
  const int64_t first_clip = refs[members.front()].clip;
  const motion::Skeleton& skeleton = clips_[first_clip].skeleton;  // the same offsets for every member
  // Each window's frames in the clip's own frame; those played at another
  // speed re-timed together (play_at_speeds), their positions from one
  // forward kinematics.
  std::vector<torch::Tensor> rotations(static_cast<size_t>(n)), roots(static_cast<size_t>(n)),
      positions(static_cast<size_t>(n));
  std::vector<int64_t> played, mirrored;
  std::vector<PlayedSpan> spans;
  for (int64_t k = 0; k < n; ++k) {
    const WindowRef& ref = refs[members[k]];
    const Clip& clip = clips_[ref.clip];
    if (ref.mirrored) mirrored.push_back(k);
    if (ref.speed == 1.0) {
      const auto i = static_cast<size_t>(k);
      rotations[i] = clip.rotations.narrow(0, ref.start, frames);
      roots[i] = clip.root_positions.narrow(0, ref.start, frames);
      positions[i] = positions_[ref.clip].narrow(0, ref.start, frames);
    } else {
      spans.push_back({&clip, ref.start, frames, ref.speed});
      played.push_back(k);
    }
  }
  const int64_t joints = skeleton.num_joints();
  const auto fk_of = [&](const torch::Tensor& local, const torch::Tensor& root_positions) {
    const int64_t count = local.size(0);
    return motion::forward_kinematics(local.flatten(0, 1), root_positions.flatten(0, 1), skeleton)
        .positions.view({count, frames, joints, 3});
  };
  if (!spans.empty()) {  // re-timed together: one interpolation, one forward kinematics
    const PlayedFrames at_speed = play_at_speeds(spans);
    const torch::Tensor fk = fk_of(motion::quat_to_matrix(at_speed.rotations), at_speed.root_positions);
    for (size_t m = 0; m < played.size(); ++m) {
      const auto k = static_cast<size_t>(played[m]);
      rotations[k] = at_speed.rotations[static_cast<int64_t>(m)];
      roots[k] = at_speed.root_positions[static_cast<int64_t>(m)];
      positions[k] = fk[static_cast<int64_t>(m)];
    }
  }
  const torch::Tensor rotation = torch::stack(rotations), root = torch::stack(roots);  // [n,T,J,4], [n,T,3]
  const CanonicalMotion canonical =
      canonicalize_windows(rotation, root, torch::stack(positions), clip_facing_[static_cast<size_t>(first_clip)]);
  torch::Tensor local = motion::quat_to_matrix(canonical.rotations);  // [n,T,J,3,3]
  torch::Tensor canonical_root = canonical.root_positions, canonical_positions = canonical.positions;
  if (!mirrored.empty()) {  // the canonical frame faces +Z: its mirror plane is x = 0
    const torch::Tensor which = torch::tensor(mirrored, torch::kInt64);
    const int64_t count = which.size(0);
    const auto image = mirror_motion(local.index_select(0, which).flatten(0, 1),
                                     canonical_root.index_select(0, which).flatten(0, 1), skeleton.parents,
                                     mirror_map(clip_skeleton_[static_cast<size_t>(first_clip)]));
    const torch::Tensor image_local = image.local_rotations.view({count, frames, joints, 3, 3});
    const torch::Tensor image_root = image.root_positions.view({count, frames, 3});
    local.index_copy_(0, which, image_local);
    canonical_root.index_copy_(0, which, image_root);
    canonical_positions.index_copy_(0, which, fk_of(image_local, image_root));
  }
  const torch::Tensor rot6d = motion::matrix_to_6d(local);
  for (int64_t k = 0; k < n; ++k) {
    const WindowRef& ref = refs[members[k]];
    const Clip& clip = clips_[ref.clip];
    Window& w = out[members[k]];
    w.rot6d = rot6d[k].contiguous();
    w.root = canonical_root[k].contiguous();
    w.positions = canonical_positions[k].contiguous();
    w.times = torch::arange(frames, torch::kFloat64).div(clip.fps).to(torch::kFloat32);
    w.clip_index = ref.clip;
    w.start_frame = ref.start;
    w.skeleton_index = clip_skeleton_[ref.clip];
    w.labels = clip.labels;
  }
}

RootNormalization NormalizationStats::root_of(const motion::Skeleton& skeleton) const {
  const int64_t t = topology_of(skeleton);
  if (t >= 0) return topologies[static_cast<size_t>(t)].root;
  return {root_mean, root_std};
}

int64_t NormalizationStats::topology_of(const motion::Skeleton& skeleton) const {
  for (size_t t = 0; t < topologies.size(); ++t)
    if (topologies[t].names == skeleton.names && topologies[t].parents == skeleton.parents)
      return static_cast<int64_t>(t);
  return -1;
}

}  // namespace funphase::data
