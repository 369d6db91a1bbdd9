// Clips cut into fixed-length windows for training, split by clip into
// train / validation / test, with normalisation statistics.
//
// Usage:
//   auto clips = load_clips_cached("/data/mann_dog", {}).clips;
//   MotionDataset dataset(std::move(clips), {.fps = 60, .window_frames = 121});
//   Batch batch = make_batch(dataset, dataset.windows(Split::Train), torch::kCPU);  // batch.h
//   save_dataset_meta(run_dir, dataset.meta());
#pragma once

#include <cstdint>
#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include <nlohmann/json_fwd.hpp>
#include <torch/types.h>

#include "funphase/data/canonical.h"
#include "funphase/data/clip.h"
#include "funphase/data/mirror.h"
#include "funphase/motion/skeleton.h"

namespace funphase::data {

enum class Split : uint8_t { Train = 0, Val = 1, Test = 2 };
const char* split_name(Split split);  // "train", "val", "test"

struct DatasetOptions {
  double fps = 0.0;              // resample every clip to this rate; 0 keeps each clip's own
  int64_t window_frames = 60;    // T >= 2 frames per window
  int64_t stride = 10;           // frames between window starts, >= 1
  double val_fraction = 0.1;     // share of clips, in [0, 1)
  double test_fraction = 0.1;    // share of clips, in [0, 1); val + test < 1
  uint64_t seed = 0;             // decides the split; same seed and clips, same split
  // Split every clip in time instead of holding whole clips out: for a few
  // long takes (the 100STYLE sample has 3), where a split by clip leaves
  // nothing to train or test on. See split_clips_in_time.
  bool split_in_time = false;
};
// Throws funphase::Error naming the first bad field.
void validate_dataset_options(const DatasetOptions& options);

// The options as run folders record them ({"fps", "window_frames", "stride",
// "val_fraction", "test_fraction", "seed", "split_in_time"}) and back;
// missing keys keep their defaults (runs written before a key existed);
// an unknown key or a value of the wrong type (8.9 for an integer) is an
// Error naming it ("options.stride: expected an integer, got 8.9").
nlohmann::json dataset_options_to_json(const DatasetOptions& options);
DatasetOptions dataset_options_from_json(const nlohmann::json& j);

// With options.split_in_time, every clip of N frames becomes up to three
// clips, in order: frames [0, N - v - t) "train", then v = round(val_fraction
// * N) frames "val", then the last t = round(test_fraction * N) frames "test"
// (Clip::predefined_split; names get "#train" / "#val" / "#test"; empty parts
// are left out). The clip's own predefined split is replaced. Without
// split_in_time the clips come back unchanged. MotionDataset applies it;
// code that reproduces a run's split on freshly loaded clips (evaluation)
// applies it first too.
std::vector<Clip> split_clips_in_time(std::vector<Clip> clips, const DatasetOptions& options);

// Split of every clip, by clip (windows of one clip never cross splits).
// Each source (the clips sharing a skeleton name, data/sources.h) is split
// on its own, with the same seed, by the rules below, so a source keeps its
// held-out clips whatever else is trained beside it; with one source this is
// a split of all the clips. Within a source: when any clip has a predefined_split, "test" clips form the test set and
// "val" clips the validation set; when none is "val", val_fraction of the
// others (rounded, drawn by the seed) are; test_fraction is then unused. Otherwise the clips are shuffled with the
// seed (mt19937_64, Fisher-Yates: identical on every platform) and the first
// round(test_fraction * N) are test, the next round(val_fraction * N) val,
// keeping at least one train clip.
std::vector<Split> split_clips(const std::vector<Clip>& clips, const DatasetOptions& options);

// A window: `clip` index into MotionDataset::clips(), first frame `start`.
// `speed` plays the clip faster (> 1) or slower (< 1): window frame i is the
// clip at frame start + i·speed (SLERP of rotations, linear root between the
// neighbouring frames), still i / fps seconds into the window. 1 = as
// recorded (the stored windows); anything else is training augmentation.
// `mirrored`: the window's left-right mirror image (mirror.h), augmentation too.
struct WindowRef {
  int64_t clip = 0;
  int64_t start = 0;
  double speed = 1.0;
  bool mirrored = false;
  bool operator==(const WindowRef& o) const {
    return clip == o.clip && start == o.start && speed == o.speed && mirrored == o.mirrored;
  }
};

// `ref` played at `speed` (> 0), its start moved back as far as needed for the
// window's last frame, start + (window_frames - 1)·speed, to stay inside a clip
// of `clip_frames` frames; the speed is lowered only when even start 0 is too
// late. Throws funphase::Error for a speed that is not finite and positive.
WindowRef at_speed(const WindowRef& ref, double speed, int64_t clip_frames, int64_t window_frames);

// One window in its canonical frame (canonical.h), float32 on the CPU.
struct Window {
  torch::Tensor rot6d;      // [T, J, 6] local rotations, root turned to face +Z at frame 0
  torch::Tensor root;       // [T, 3] root position, cm; x = z = 0 at frame 0
  torch::Tensor positions;  // [T, J, 3] global joint positions (FK), canonical frame, cm
  torch::Tensor times;      // [T] seconds from the window start: t / fps
  int64_t clip_index = 0;
  int64_t start_frame = 0;
  int64_t skeleton_index = 0;  // into MotionDataset::skeletons()
  std::map<std::string, std::string> labels;
};

// A root normalisation: normalised = (root_cm - mean) / std, per axis.
struct RootNormalization {
  std::vector<double> mean{0, 0, 0};  // cm
  std::vector<double> std{1, 1, 1};   // cm, > 0
};

// Normalisation statistics computed over the train windows (after
// canonicalisation), per skeleton topology (AnyTop normalises per character:
// a chicken's root is not scaled by a human's) and pooled over all of them.
// Standard deviations are floored (root 1e-3 cm, 6D 1e-4) so constant
// channels do not divide by zero; with no train windows the means are 0 and
// the deviations 1.
struct NormalizationStats {
  std::vector<double> root_mean{0, 0, 0};  // pooled over every topology, per axis, cm
  std::vector<double> root_std{1, 1, 1};
  struct Topology {
    std::vector<std::string> names;  // joint names and parents identify the topology
    std::vector<int64_t> parents;
    torch::Tensor rot6d_mean;        // [J, 6] float32
    torch::Tensor rot6d_std;         // [J, 6] float32
    RootNormalization root;          // this topology's train windows only
  };
  std::vector<Topology> topologies;
  // False for statistics read from a dataset_meta.json written before
  // per-topology root statistics (each topology then holds the pooled ones).
  bool root_per_topology = true;
  // Index of the topology of `skeleton`, or -1.
  int64_t topology_of(const motion::Skeleton& skeleton) const;
  // The root normalisation windows on `skeleton` are read with: its
  // topology's, or for a skeleton the statistics never saw (an unseen
  // skeleton, encoded zero-shot) the pooled one. With one topology the two
  // are equal.
  RootNormalization root_of(const motion::Skeleton& skeleton) const;
};

// What a trained model needs to read new data like its training data.
struct DatasetMeta {
  DatasetOptions options;
  NormalizationStats stats;
  std::map<std::string, std::vector<std::string>> label_values;  // kind -> sorted distinct values
  // The clips as read (after split_in_time, before resampling): how many,
  // and a 64-bit FNV-1a hash of each one's name, fps, frame count, the bytes
  // of its rotations and root positions (float32), its skeleton's offsets
  // and its labels, as 16 hex digits. What a resume checks so that a clip
  // changed too little to move the statistics is still noticed; "" in
  // metadata written before it was kept. Exact bytes: reading the same BVH
  // files on another CPU could in principle round a converted rotation
  // differently in its last bit (the clip cache's bytes are the same
  // everywhere).
  int64_t clip_count = 0;
  std::string clip_fingerprint;
};

// The fingerprint above for `clips`.
std::string clips_fingerprint(const std::vector<Clip>& clips);

// Writes `dir`/dataset_meta.json atomically (creating `dir`).
void save_dataset_meta(const std::filesystem::path& dir, const DatasetMeta& meta);
// Reads it back; throws funphase::InputError naming the file when missing or malformed.
DatasetMeta load_dataset_meta(const std::filesystem::path& dir);
// For a resume: throws funphase::Error naming `dir`/dataset_meta.json, the
// data path and what differs (options, labels, skeletons, statistics, the
// clips' fingerprint where the saved metadata has one) unless
// `current` (the dataset loaded now from `data_path`) equals the saved one
// (statistics within a relative 1e-6). A run resumed on other data would normalise it differently.
void check_same_dataset(const std::filesystem::path& dir, const DatasetMeta& current, const std::string& data_path);

class MotionDataset {
 public:
  // Cuts the clips in time when options.split_in_time (split_clips_in_time:
  // clips() are then the parts), resamples (options.fps > 0), splits, enumerates windows and computes the
  // statistics. Clips shorter than window_frames give no windows. Throws
  // funphase::Error for bad options or an invalid clip. When `reuse` is
  // given its statistics and label vocabulary replace the computed ones
  // (evaluation with the training set's normalisation); clips on a topology
  // it does not hold (an unseen skeleton) are read with its pooled root
  // normalisation (NormalizationStats::root_of).
  MotionDataset(std::vector<Clip> clips, DatasetOptions options, const DatasetMeta* reuse = nullptr);

  const DatasetOptions& options() const { return options_; }
  const std::vector<Clip>& clips() const { return clips_; }
  Split split_of(int64_t clip) const { return splits_[clip]; }
  // One skeleton per distinct topology + offsets, in first-seen clip order.
  const std::vector<motion::Skeleton>& skeletons() const { return skeletons_; }
  int64_t skeleton_index_of(int64_t clip) const { return clip_skeleton_[clip]; }
  int64_t max_joints() const;

  // Windows of one split, clip-major, start-ascending.
  const std::vector<WindowRef>& windows(Split split) const { return windows_[static_cast<int>(split)]; }
  // Builds a window (canonicalisation and FK slices); throws funphase::Error
  // for a ref outside the dataset, or a mirrored one on a skeleton without a mirror map.
  Window window(const WindowRef& ref) const;
  // window() of every ref, in their order, built a skeleton at a time: one
  // forward kinematics, canonicalisation and 6D conversion for all of a
  // skeleton's windows instead of one each (the per-operation cost of small
  // tensors was most of a training batch). The same windows as window()
  // (which is this for one ref), to the bit; the same errors, before any is built.
  // A skeleton's windows are views of one block each (disjoint slices): a
  // kept window keeps its block alive. Clips are float32 (every loader's).
  std::vector<Window> windows_of(const std::vector<WindowRef>& refs) const;
  // How skeleton `skeleton` (index into skeletons()) is mirrored, estimated
  // from its train clips (mirror.h). Throws funphase::Error naming the
  // skeleton and why when it cannot be (joint names without sides, partners
  // that are not mirror images, no train clips).
  const MirrorMap& mirror_map(int64_t skeleton) const;

  const NormalizationStats& stats() const { return meta_.stats; }
  const std::map<std::string, std::vector<std::string>>& label_values() const { return meta_.label_values; }
  // Index of `value` in the vocabulary of `kind`, -1 when unknown.
  int64_t label_index(const std::string& kind, const std::string& value) const;
  const DatasetMeta& meta() const { return meta_; }

  // Global positions of a whole clip [T, J, 3] (FK, original frame, cm).
  const torch::Tensor& clip_positions(int64_t clip) const { return positions_[clip]; }

 private:
  void compute_statistics();
  void check_window_ref(const WindowRef& ref) const;  // window()'s errors
  // windows_of for the refs at `members`, all on one skeleton, into `out`.
  void build_windows(const std::vector<WindowRef>& refs, const std::vector<size_t>& members,
                     std::vector<Window>& out) const;

  DatasetOptions options_;
  std::vector<Clip> clips_;
  std::vector<Split> splits_;
  std::vector<motion::Skeleton> skeletons_;
  std::vector<int64_t> clip_skeleton_;
  std::vector<FacingJoints> clip_facing_;
  std::vector<torch::Tensor> positions_;
  std::vector<MirrorMap> mirrors_;            // per skeleton; empty partner list where refused
  std::vector<std::string> mirror_refusals_;  // per skeleton: why it cannot be mirrored, "" when it can
  std::vector<WindowRef> windows_[3];
  DatasetMeta meta_;
};

}  // namespace funphase::data
