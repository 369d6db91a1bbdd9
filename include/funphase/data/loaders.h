// Loading a dataset of clips from BVH files on disk, with each dataset's
// labels and official splits.
//
// Formats (see docs/data.md):
// - BandaiNamco: `<stem>.json` beside each BVH holds {"content": i, "style": j},
//   0-based indices into cfg/content_label.txt and cfg/style_label.txt of the
//   subset (dataset-1 and dataset-2 each have their own cfg folder, found in
//   the BVH's folder or up to two levels above). Labels {"content", "style"}.
// - Style100: the style is the file name up to its first '_', matched
//   case-insensitively against style_names.txt (same search) when present,
//   and spelled as listed there: "angry_reference.bvh" -> {"style": "Angry"}.
// - MannDog: no labels; pan_split_train.txt / pan_split_test.txt (same
//   search) set Clip::predefined_split to "train" / "test".
// - Generic: labels[label_kind] = first capture group of `label_pattern`
//   searched in the path relative to the loaded folder ('/' separators);
//   no label when the pattern is empty or does not match.
// - Synthetic: the path "synthetic" (exactly) is the embedded procedural set
//   (data/synthetic.h); nothing is read from disk.
#pragma once

#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include "funphase/data/clip.h"

namespace funphase::data {

enum class DatasetFormat { Auto, BandaiNamco, Style100, MannDog, Generic, Synthetic };

// "auto", "bandai", "100style", "dog", "generic", "synthetic".
const char* format_name(DatasetFormat format);
// Inverse of format_name (also accepts "bandai_namco", "mann_dog");
// throws funphase::Error listing the valid names.
DatasetFormat parse_format(const std::string& name);

struct LoadOptions {
  DatasetFormat format = DatasetFormat::Auto;  // Auto: decided per file from the files around it
  std::string label_pattern;                   // Generic only: ECMAScript regex with one capture group
  std::string label_kind = "label";            // Generic only: key of the captured label
};

// The format Auto resolves to for one BVH file: Synthetic for "synthetic",
// else BandaiNamco when a cfg/content_label.txt is found in the file's
// folder or up to two levels above (searching nearest first), Style100 when
// style_names.txt is, MannDog when pan_split_train.txt is, else Generic.
DatasetFormat detect_format(const std::filesystem::path& bvh_file);

// Every regular file below `folder` (recursively) whose path `keep` accepts,
// sorted by path relative to the folder. Symlinked folders are followed, but
// each real folder once (a link back up, a loop, or a second link to the
// same folder is not walked again), and a file reached twice (a symlinked
// copy) is listed once, at its first path. Throws funphase::Error naming
// the folder when it cannot be listed.
std::vector<std::filesystem::path> list_files_once(const std::filesystem::path& folder,
                                                   const std::function<bool(const std::filesystem::path&)>& keep);

// The BVH files (extension .bvh, any case) of `path`: the file itself, or
// every one below the folder (list_files_once).
// Throws funphase::Error when the path does not exist or holds no BVH file.
std::vector<std::filesystem::path> list_bvh_files(const std::filesystem::path& path);

// Every clip of `path` (file or folder), in list_bvh_files order; names are
// file stems (relative paths without extension where stems collide).
// Throws funphase::InputError naming the file for an unreadable or malformed
// BVH or label file, and funphase::Error for a bad label_pattern.
std::vector<Clip> load_clips(const std::filesystem::path& path, const LoadOptions& options = {});

// One BVH file in format `format` (not Auto); `root` is the folder that
// relative paths for Generic labels start from.
Clip load_clip_file(const std::filesystem::path& file, const std::filesystem::path& root, DatasetFormat format,
                    const LoadOptions& options);

}  // namespace funphase::data
