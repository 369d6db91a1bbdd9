// Writing files so that nothing already written is lost: the content goes to a
// temporary file beside the target, is flushed to disk, then renamed over the
// target. A crash mid-write leaves the previous file intact.
#pragma once

#include <filesystem>
#include <functional>
#include <ostream>
#include <string_view>

namespace funphase {

// Calls `write` with a stream on a temporary file in the target's folder, then
// fsyncs and renames it to `path`. Creates missing parent folders. If `write`
// throws or the stream fails, the temporary file is removed, `path` is left
// untouched, and a funphase::Error naming `path` is thrown.
void write_file_atomically(const std::filesystem::path& path,
                           const std::function<void(std::ostream&)>& write);

// Convenience: atomically replaces `path` with exactly `content`.
void write_text_atomically(const std::filesystem::path& path, std::string_view content);

// Reads a whole file; throws funphase::Error naming the file if it cannot.
std::string read_file(const std::filesystem::path& path);

}  // namespace funphase
