// Small pieces shared by several subcommands: reading one clip, writing a
// clip as BVH, parsing joint lists.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "funphase/data/clip.h"
#include "funphase/motion/skeleton.h"

namespace funphase::cli {

// The single clip of a BVH file (any format the loaders know); throws
// funphase::Error naming the file.
data::Clip read_clip(const std::filesystem::path& file);

// Writes `clip` as BVH atomically and prints "wrote PATH (N frames at F fps)".
void write_clip(const std::filesystem::path& file, const data::Clip& clip);

// "LeftLeg,RightLeg" or "3,4" -> joint indices (names and indices may mix);
// throws funphase::Error naming the unknown joint.
std::vector<int64_t> parse_joint_list(const std::string& list, const motion::Skeleton& skeleton);

}  // namespace funphase::cli
