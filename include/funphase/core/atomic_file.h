// Writing files so that nothing already written is lost: the content goes to a
// temporary file beside the target, is flushed to disk, then renamed over the
// target. A crash mid-write leaves the previous file intact.
#pragma once

#include <cstdint>
#include <filesystem>
#include <functional>
#include <ostream>
#include <string_view>

namespace funphase {

// Calls `write` with a stream on a temporary file in the target's folder,
// flushes, closes and fsyncs it, calls `verify` (when given) with the
// temporary file's path, renames it to `path` and fsyncs the folder (the
// current one for a bare name). Creates missing parent folders. If `write` or
// `verify` throws, or any write, close or fsync of the file fails (a full
// disk), the temporary file is removed, `path` is left as it was, and a
// funphase::Error naming `path` is thrown. (A failed fsync of the folder after
// the rename is reported too, with the new file already in place.)
void write_file_atomically(const std::filesystem::path& path, const std::function<void(std::ostream&)>& write,
                           const std::function<void(const std::filesystem::path&)>& verify = {});

// Convenience: atomically replaces `path` with exactly `content`.
void write_text_atomically(const std::filesystem::path& path, std::string_view content);

// fsyncs an existing file written by other means (an append-only log), so
// what was flushed to it is on disk; throws funphase::Error naming it on failure.
void sync_file(const std::filesystem::path& path);

// Largest file read_file reads by default: 4 GiB, far above any BVH, JSON or
// cache funphase reads, far below what a mistaken path (a disk image) holds.
inline constexpr uint64_t kMaxReadBytes = uint64_t{4} << 30;

// Reads a whole file; throws funphase::Error naming the file if it cannot or
// when it is larger than `max_bytes`.
std::string read_file(const std::filesystem::path& path, uint64_t max_bytes = kMaxReadBytes);

}  // namespace funphase
