#include "funphase/core/atomic_file.h"

#include <fcntl.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <cstring>
#include <fstream>
#include <random>
#include <sstream>
#include <vector>

#include "funphase/core/error.h"

namespace funphase {
namespace fs = std::filesystem;

namespace {
fs::path temporary_sibling(const fs::path& path) {
  static std::atomic<uint64_t> counter{0};
  std::random_device rd;
  return path.parent_path() /
         ("." + path.filename().string() + ".tmp." + std::to_string(::getpid()) + "." +
          std::to_string(counter++) + "." + std::to_string(rd() % 100000));
}

// fsync of a file or folder; a failure means the data may not be on disk, so
// it is an error for the file being written (`target` names it).
void fsync_path(const fs::path& path, const fs::path& target, int flags) {
  const int fd = ::open(path.c_str(), flags);
  if (fd < 0) throw Error(target.string() + ": cannot open " + path.string() + " to sync it: " + std::strerror(errno));
  const bool synced = ::fsync(fd) == 0;
  const int sync_errno = errno;
  const bool closed = ::close(fd) == 0;
  if (!synced) throw Error(target.string() + ": fsync of " + path.string() + " failed: " + std::strerror(sync_errno));
  if (!closed) throw Error(target.string() + ": close of " + path.string() + " failed: " + std::strerror(errno));
}
}  // namespace

void write_file_atomically(const fs::path& path, const std::function<void(std::ostream&)>& write,
                           const std::function<void(const fs::path&)>& verify) {
  // A bare name ("log.json") lives in the current folder: that folder is the
  // one whose entry the rename changes, and the one to sync.
  const fs::path target = path.has_parent_path() ? path : fs::path(".") / path;
  const fs::path parent = target.parent_path();
  {
    std::error_code ec;
    fs::create_directories(parent, ec);
    if (ec) throw Error(path.string() + ": cannot create folder " + parent.string() + ": " + ec.message());
  }
  const fs::path tmp = temporary_sibling(target);
  try {
    {
      std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
      if (!out) throw Error(path.string() + ": cannot open " + tmp.string() + " for writing: " + std::strerror(errno));
      write(out);
      out.flush();
      if (!out) throw Error(path.string() + ": write failed (disk full?)");
      out.close();
      if (!out) throw Error(path.string() + ": closing " + tmp.string() + " failed (disk full?)");
    }
    fsync_path(tmp, path, O_RDONLY);
    if (verify) verify(tmp);
    std::error_code ec;
    fs::rename(tmp, target, ec);
    if (ec) throw Error(path.string() + ": cannot rename temporary file into place: " + ec.message());
  } catch (...) {
    std::error_code ignored;
    fs::remove(tmp, ignored);
    throw;
  }
  // The rename is done: the new file is in place. Its folder entry is synced
  // where the filesystem can (some FUSE, 9p and vboxsf mounts refuse fsync on
  // a folder with EINVAL or ENOTSUP: nothing more can be done there).
  const int fd = ::open(parent.c_str(), O_RDONLY | O_DIRECTORY);
  if (fd >= 0) {
    const bool synced = ::fsync(fd) == 0 || errno == EINVAL || errno == ENOTSUP;
    const int sync_errno = errno;
    ::close(fd);
    if (!synced) throw Error(path.string() + ": fsync of its folder failed after the rename: " + std::strerror(sync_errno));
  }
}

void sync_file(const fs::path& path) { fsync_path(path, path, O_RDONLY); }

void write_text_atomically(const fs::path& path, std::string_view content) {
  write_file_atomically(path, [&](std::ostream& out) { out.write(content.data(), static_cast<std::streamsize>(content.size())); });
}

std::string read_file(const fs::path& path, uint64_t max_bytes) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw Error(path.string() + ": cannot open for reading: " + std::strerror(errno));
  std::error_code ec;
  const uint64_t size = fs::file_size(path, ec);
  if (!ec && size > max_bytes)
    throw Error(path.string() + ": " + std::to_string(size) + " bytes is over the limit of " +
                std::to_string(max_bytes) + " bytes for one file");
  // Read in chunks and counted, so that what has no size to ask (a pipe,
  // /dev/zero) is bounded by the same limit.
  std::string content;
  std::vector<char> chunk(1 << 16);
  while (in) {
    in.read(chunk.data(), static_cast<std::streamsize>(chunk.size()));
    const auto got = static_cast<uint64_t>(in.gcount());
    if (content.size() + got > max_bytes) {
      throw Error(path.string() + ": over the limit of " + std::to_string(max_bytes) + " bytes for one file");
    }
    content.append(chunk.data(), static_cast<size_t>(got));
  }
  if (in.bad()) throw Error(path.string() + ": read failed");
  return content;
}

}  // namespace funphase
