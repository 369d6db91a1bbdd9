// Small pieces shared by several subcommands: reading one clip, writing a
// clip as BVH, parsing joint lists.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "funphase/data/clip.h"
#include "funphase/motion/skeleton.h"
#include "funphase/train/run.h"
#include "funphase/train/step_driver.h"

namespace funphase::cli {

// The single clip of a BVH file (any format the loaders know); throws
// funphase::Error naming the file.
data::Clip read_clip(const std::filesystem::path& file);

// Writes `clip` as BVH atomically and prints "wrote PATH (N frames at F fps)".
void write_clip(const std::filesystem::path& file, const data::Clip& clip);

// Says on stderr ("funphase COMMAND: note: ...") when `clip`'s skeleton is
// not one `trained` was trained on: it is then read zero-shot
// (train::skeleton_for), which a user should know before trusting the result.
void note_unseen_skeleton(const train::TrainedModel& trained, const data::Clip& clip, const std::string& command);

// "LeftLeg,RightLeg" or "3,4" -> joint indices (names and indices may mix);
// throws funphase::Error naming the unknown joint.
std::vector<int64_t> parse_joint_list(const std::string& list, const motion::Skeleton& skeleton);

// Whether this process speaks for the run: true in a single process and on
// the primary of a data-parallel group (the other ranks train silently).
bool primary_process();

// --device for a training process: parse_device(spec), and in a group whose
// processes share a machine's GPUs, "cuda" means cuda:LOCAL_RANK.
c10::Device training_device(const std::string& spec);

// How a training subcommand shows its run: the library's lines about the run
// as "funphase COMMAND: line" on stderr, the progress bar and warnings as the
// driver draws them. On a rank other than the primary, only warnings.
train::Reporting command_reporting(const std::string& command);

// --steps N on --resume: returns N, and when it differs from the run's
// recorded `saved` total says so on stderr (the trainer records the new total
// in config.json, and the learning-rate schedule follows it from the
// checkpoint on, so the rates differ from the original run's).
int64_t extended_steps(const std::string& command, int64_t asked, int64_t saved);

// The training flags train-diffusion and train-controller share (--steps,
// --batch-size, --lr, --seed, --checkpoint-every), copied from `args` into
// a preset's training options only where the user gave them on `sub`.
template <class Args, class Options>
void apply_shared_train_flags(const Args& args, const CLI::App& sub, Options& train) {
  if (sub.count("--steps")) train.steps = args.steps;
  if (sub.count("--batch-size")) train.batch_size = args.batch_size;
  if (sub.count("--lr")) train.lr = args.lr;
  if (sub.count("--seed")) train.seed = args.seed;
  if (sub.count("--checkpoint-every")) train.checkpoint_every = args.checkpoint_every;
}

}  // namespace funphase::cli
