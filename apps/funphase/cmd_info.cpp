// funphase info FILE|DIR: what a BVH file or a dataset folder holds.
#include <cmath>
#include <cstdio>
#include <iostream>
#include <map>
#include <set>
#include <sstream>

#include <torch/torch.h>

#include "command.h"
#include "funphase/core/error.h"
#include "funphase/data/cache.h"
#include "funphase/data/loaders.h"
#include "funphase/motion/contacts.h"
#include "funphase/motion/kinematics.h"
#include "funphase/motion/rotation.h"

namespace funphase::cli::cmd_info {
namespace {

namespace fs = std::filesystem;

struct InfoOptions {
  std::string path;
  std::string format = "auto";
  std::string label_pattern;
  std::string label_kind = "label";
  bool no_cache = false;
};

struct ContactSummary {
  std::vector<int64_t> feet;
  std::vector<double> share;  // per foot, fraction of frames in contact
  double ground = 0;
};

ContactSummary contacts_of(const data::Clip& clip) {
  ContactSummary s;
  s.feet = motion::find_foot_joints(clip.skeleton);
  if (s.feet.empty()) return s;
  torch::NoGradGuard no_grad;
  torch::Tensor positions =
      motion::forward_kinematics(motion::quat_to_matrix(clip.rotations), clip.root_positions, clip.skeleton).positions;
  s.ground = motion::ground_height(positions, s.feet);
  torch::Tensor flags = motion::foot_contacts(positions, s.feet, clip.fps, s.ground).to(torch::kFloat64);
  torch::Tensor share = flags.mean(0);
  for (size_t f = 0; f < s.feet.size(); ++f) s.share.push_back(share[f].item<double>());
  return s;
}

std::string labels_text(const data::Clip& clip) {
  std::string out;
  for (const auto& [kind, value] : clip.labels) out += (out.empty() ? "" : " ") + kind + "=" + value;
  return out.empty() ? "(none)" : out;
}

std::string fixed(double v, int digits) {
  std::ostringstream s;
  s.setf(std::ios::fixed);
  s.precision(digits);
  s << v;
  return s.str();
}

void print_tree(const motion::Skeleton& s, int64_t joint, int depth) {
  std::cout << "  " << std::string(2 * depth, ' ') << s.names[joint] << "\n";
  for (int64_t child : s.children(joint)) print_tree(s, child, depth + 1);
}

void print_file(const data::Clip& clip) {
  std::cout << "file: " << clip.source << "\n";
  std::cout << "skeleton: " << clip.num_joints() << " joints, root " << clip.skeleton.names[0] << "\n";
  print_tree(clip.skeleton, 0, 0);
  std::cout << "fps: " << clip.fps << "\n";
  std::cout << "frames: " << clip.num_frames() << "\n";
  std::cout << "duration: " << fixed(clip.duration_seconds(), 2) << " s\n";
  std::cout << "labels: " << labels_text(clip) << "\n";
  if (!clip.predefined_split.empty()) std::cout << "split: " << clip.predefined_split << " (dataset list)\n";
  ContactSummary c = contacts_of(clip);
  if (c.feet.empty()) {
    std::cout << "foot joints: none found\n";
    return;
  }
  std::cout << "foot joints:";
  for (int64_t f : c.feet) std::cout << " " << clip.skeleton.names[f];
  std::cout << "\ncontacts (ground " << fixed(c.ground, 1) << " cm):";
  for (size_t f = 0; f < c.feet.size(); ++f)
    std::cout << " " << clip.skeleton.names[c.feet[f]] << " " << fixed(100 * c.share[f], 1) << "%";
  std::cout << "\n";
}

void print_folder(const std::vector<data::Clip>& clips) {
  int64_t frames = 0;
  double seconds = 0;
  std::set<std::vector<std::string>> topologies;
  std::map<std::string, std::map<std::string, int>> label_counts;
  std::map<std::string, int> splits;
  for (const auto& clip : clips) {
    ContactSummary c = contacts_of(clip);
    std::cout << clip.name << ": " << clip.num_joints() << " joints, " << clip.fps << " fps, " << clip.num_frames()
              << " frames, " << fixed(clip.duration_seconds(), 2) << " s, labels " << labels_text(clip);
    if (!clip.predefined_split.empty()) std::cout << ", split " << clip.predefined_split;
    std::cout << ", contacts";
    if (c.feet.empty()) std::cout << " (no feet)";
    for (size_t f = 0; f < c.feet.size(); ++f)
      std::cout << " " << clip.skeleton.names[c.feet[f]] << " " << fixed(100 * c.share[f], 0) << "%";
    std::cout << "\n";
    frames += clip.num_frames();
    seconds += clip.duration_seconds();
    topologies.insert(clip.skeleton.names);
    for (const auto& [kind, value] : clip.labels) ++label_counts[kind][value];
    if (!clip.predefined_split.empty()) ++splits[clip.predefined_split];
  }
  std::cout << "total: " << clips.size() << " clips, " << frames << " frames, " << fixed(seconds, 1) << " s, "
            << topologies.size() << (topologies.size() == 1 ? " skeleton topology" : " skeleton topologies") << "\n";
  for (const auto& [kind, counts] : label_counts) {
    std::cout << "labels " << kind << " (" << counts.size() << "):";
    for (const auto& [value, n] : counts) std::cout << " " << value << "=" << n;
    std::cout << "\n";
  }
  for (const auto& [split, n] : splits) std::cout << "split " << split << ": " << n << " clips\n";
}

std::function<int()> setup(CLI::App& app) {
  auto options = std::make_shared<InfoOptions>();
  app.add_option("path", options->path, "BVH file, dataset folder, or \"synthetic\"")->required();
  app.add_option("--format", options->format, "auto, bandai, 100style, dog, generic or synthetic")
      ->capture_default_str();
  app.add_option("--label-pattern", options->label_pattern,
                 "generic format: regex with one capture group over the relative path, e.g. 'style=([a-z]+)_'");
  app.add_option("--label-kind", options->label_kind, "generic format: name of the captured label")
      ->capture_default_str();
  app.add_flag("--no-cache", options->no_cache, "parse the folder even when a clip cache is valid");
  return [options] {
    data::LoadOptions load;
    load.format = data::parse_format(options->format);
    load.label_pattern = options->label_pattern;
    load.label_kind = options->label_kind;
    const fs::path path = options->path;
    const bool folder = path == "synthetic" || fs::is_directory(path);
    if (!folder) {
      if (!fs::exists(path)) throw Error(options->path + ": no such file or folder");
      print_file(data::load_clips(path, load).at(0));
      return 0;
    }
    data::CacheOptions cache;
    cache.enabled = !options->no_cache;
    print_folder(data::load_clips_cached(path, load, cache).clips);
    return 0;
  };
}

}  // namespace

FUNPHASE_COMMAND("info", "Describe a BVH file or a dataset folder (skeleton, frames, labels, contacts)", 10, setup);

}  // namespace funphase::cli::cmd_info
