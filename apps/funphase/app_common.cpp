#include "app_common.h"

#include <cstdio>
#include <sstream>

#include <torch/cuda.h>

#include "funphase/core/error.h"
#include "funphase/data/loaders.h"
#include "funphase/io/bvh.h"
#include "funphase/runtime/process_group.h"
#include "funphase/runtime/runtime.h"

namespace funphase::cli {

bool primary_process() {
  const auto group = default_process_group();
  return !group || group->primary();
}

c10::Device training_device(const std::string& spec) {
  c10::Device device = parse_device(spec);
  const auto group = default_process_group();
  // "cuda" and "auto" mean this process's GPU; "cuda:N" is taken as given.
  if (group && device.is_cuda() && (spec == "cuda" || spec == "auto")) {
    const int local = group->options().local_rank;
    const auto count = static_cast<int>(torch::cuda::device_count());
    if (local >= count) {
      throw Error("--device " + spec + ": LOCAL_RANK " + std::to_string(local) + " has no GPU (" +
                  std::to_string(count) + " on this machine)");
    }
    device = c10::Device(c10::DeviceType::CUDA, static_cast<c10::DeviceIndex>(local));
  }
  return device;
}

train::Reporting command_reporting(const std::string& command) {
  train::Reporting r;
  if (!primary_process()) {
    r.quiet = true;
    r.note = [](const std::string&) {};
    return r;
  }
  r.note = [command](const std::string& line) { std::fprintf(stderr, "funphase %s: %s\n", command.c_str(), line.c_str()); };
  return r;
}

int64_t extended_steps(const std::string& command, int64_t asked, int64_t saved) {
  if (asked != saved && primary_process()) {
    std::fprintf(stderr,
                 "funphase %s: --steps %lld on resume: the run now ends at step %lld instead of %lld; the "
                 "learning-rate schedule follows the new total from the checkpoint on (recorded in config.json)\n",
                 command.c_str(), static_cast<long long>(asked), static_cast<long long>(asked),
                 static_cast<long long>(saved));
  }
  return asked;
}

data::Clip read_clip(const std::filesystem::path& file) {
  if (!std::filesystem::is_regular_file(file)) throw Error(file.string() + ": no such file");
  auto clips = data::load_clips(file, {});
  if (clips.size() != 1) throw Error(file.string() + ": expected one clip");
  return std::move(clips.front());
}

void write_clip(const std::filesystem::path& file, const data::Clip& clip) {
  io::write_bvh(file, data::clip_to_bvh(clip));
  // BVH has no place for a name: the skeleton a model decoded on is said here.
  const std::string& skeleton = clip.skeleton.name;
  std::printf("wrote %s (%lld frames at %g fps) on %s%s, %lld joints\n", file.string().c_str(),
              static_cast<long long>(clip.num_frames()), clip.fps, skeleton.empty() ? "an unnamed skeleton" : "skeleton ",
              skeleton.c_str(), static_cast<long long>(clip.skeleton.num_joints()));
}

void note_unseen_skeleton(const train::TrainedModel& trained, const data::Clip& clip, const std::string& command) {
  if (trained.config.model.joint_code != "heat") return;  // refused instead (train::skeleton_for)
  for (const auto& s : trained.skeletons)
    if (s.skeleton.same_topology(clip.skeleton)) return;
  std::fprintf(stderr,
               "funphase %s: note: %s: its skeleton (%lld joints, root '%s') is not one %s was trained on; it is "
               "read zero-shot, with joint codes computed for its graph and the pooled root statistics\n",
               command.c_str(), clip.source.empty() ? clip.name.c_str() : clip.source.c_str(),
               static_cast<long long>(clip.num_joints()),
               clip.skeleton.names.empty() ? "?" : clip.skeleton.names[0].c_str(), trained.dir.c_str());
}

std::vector<int64_t> parse_joint_list(const std::string& list, const motion::Skeleton& skeleton) {
  std::vector<int64_t> out;
  std::stringstream ss(list);
  std::string item;
  while (std::getline(ss, item, ',')) {
    if (item.empty()) continue;
    int64_t index = skeleton.index_of(item);
    if (index < 0) {
      char* end = nullptr;
      long value = std::strtol(item.c_str(), &end, 10);
      if (end && *end == '\0' && value >= 0 && value < skeleton.num_joints()) index = value;
    }
    if (index < 0) throw Error("--joints: no joint '" + item + "' in the skeleton (root '" + skeleton.names[0] + "')");
    out.push_back(index);
  }
  if (out.empty()) throw Error("--joints: empty joint list");
  std::sort(out.begin(), out.end());
  out.erase(std::unique(out.begin(), out.end()), out.end());
  return out;
}

}  // namespace funphase::cli
