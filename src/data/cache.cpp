#include "funphase/data/cache.h"

#include <algorithm>
#include <cctype>
#include <cstdlib>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <set>
#include <sstream>
#include <variant>
#include <cstring>

#include "byte_codec.h"
#include "funphase/core/atomic_file.h"
#include "funphase/core/error.h"
#include "funphase/core/text.h"
#include "funphase/data/loaders.h"

namespace fs = std::filesystem;

namespace funphase::data {
namespace {

constexpr char kMagic[8] = {'F', 'P', 'C', 'L', 'I', 'P', 'S', '\n'};
// Bump when the payload layout or clip conversion changes: old caches rebuild.
constexpr uint32_t kVersion = 1;
constexpr size_t kHeaderSize = sizeof(kMagic) + sizeof(uint32_t) + 2 * sizeof(uint64_t);

struct FileStamp {
  std::string path;  // absolute
  uint64_t size = 0;
  int64_t mtime = 0;  // file clock ticks
  bool operator==(const FileStamp& o) const { return path == o.path && size == o.size && mtime == o.mtime; }
};

FileStamp stamp(const fs::path& p) {
  return {p.string(), static_cast<uint64_t>(fs::file_size(p)),
          static_cast<int64_t>(fs::last_write_time(p).time_since_epoch().count())};
}

// Every file whose content can change the loaded clips: the BVH files and the
// label/split files the loaders look for beside or above them.
std::vector<FileStamp> input_files(const fs::path& path) {
  std::set<fs::path> files;
  const fs::path root = fs::absolute(path).lexically_normal();
  auto add_markers = [&files](fs::path dir) {
    for (int level = 0; level < 3; ++level) {
      for (fs::path name : {fs::path("cfg") / "content_label.txt", fs::path("cfg") / "style_label.txt",
                            fs::path("style_names.txt"), fs::path("pan_split_train.txt"),
                            fs::path("pan_split_test.txt")}) {
        std::error_code ec;
        if (fs::is_regular_file(dir / name, ec)) files.insert(dir / name);
      }
      if (!dir.has_parent_path() || dir.parent_path() == dir) break;
      dir = dir.parent_path();
    }
  };
  if (fs::is_directory(root)) {
    // The same walk as the loader's (a symlink loop or a linked copy is
    // walked once), so the cache stamps exactly what a load reads.
    const auto inputs = list_files_once(root, [](const fs::path& p) {
      const std::string ext = ascii_lower(p.extension().string());
      return ext == ".bvh" || ext == ".json" || ext == ".txt";
    });
    files.insert(inputs.begin(), inputs.end());
    add_markers(root);
  } else {
    files.insert(root);
    fs::path json = root;
    json.replace_extension(".json");
    if (fs::is_regular_file(json)) files.insert(json);
    add_markers(root.parent_path());
  }
  std::vector<FileStamp> stamps;
  for (const auto& f : files) stamps.push_back(stamp(f));
  return stamps;
}

std::string cache_key(const fs::path& path, const LoadOptions& options) {
  std::ostringstream key;
  key << "path=" << fs::absolute(path).lexically_normal().string() << "\nformat=" << format_name(options.format)
      << "\nlabel_pattern=" << options.label_pattern << "\nlabel_kind=" << options.label_kind << "\n";
  return key.str();
}

// Header: magic, version, payload size, payload checksum; then the payload:
// key, input file stamps, clips.
std::string build_file(const std::string& key, const std::vector<FileStamp>& stamps, const std::vector<Clip>& clips) {
  codec::ByteWriter payload;
  payload.put_string(key);
  payload.put<uint64_t>(stamps.size());
  for (const auto& s : stamps) {
    payload.put_string(s.path);
    payload.put<uint64_t>(s.size);
    payload.put<int64_t>(s.mtime);
  }
  std::string clip_bytes = encode_clips(clips);
  payload.put_string(clip_bytes);
  const std::string& body = payload.bytes();
  codec::ByteWriter file;
  file.put_raw(kMagic, sizeof(kMagic));
  file.put<uint32_t>(kVersion);
  file.put<uint64_t>(body.size());
  file.put<uint64_t>(codec::checksum(body.data(), body.size()));
  file.put_raw(body.data(), body.size());
  return std::move(file.bytes());
}

// One sized read: the cache is tens of megabytes and a stream copy doubles the load time.
std::string read_whole_file(const fs::path& file) {
  std::ifstream in(file, std::ios::binary);
  if (!in) throw Error(file.string() + ": cannot open for reading");
  in.seekg(0, std::ios::end);
  const std::streamoff size = in.tellg();
  in.seekg(0, std::ios::beg);
  std::string bytes(static_cast<size_t>(std::max<std::streamoff>(size, 0)), '\0');
  if (!in.read(bytes.data(), static_cast<std::streamsize>(bytes.size()))) throw Error(file.string() + ": read failed");
  return bytes;
}

// Why a cache is not usable; `corrupt` distinguishes damage from staleness.
struct Rejection {
  std::string reason;
  bool corrupt = false;
};

std::variant<std::vector<Clip>, Rejection> read_cache(const fs::path& file, const std::string& key,
                                                      const std::vector<FileStamp>& current) {
  std::error_code ec;
  if (!fs::exists(file, ec)) return Rejection{"no cache", false};
  std::string bytes;
  try {
    bytes = read_whole_file(file);
  } catch (const Error& e) {
    return Rejection{std::string("unreadable: ") + e.what(), true};
  }
  if (bytes.size() < kHeaderSize) return Rejection{"truncated: shorter than its header", true};
  if (std::memcmp(bytes.data(), kMagic, sizeof(kMagic)) != 0) return Rejection{"not a funphase clip cache", true};
  codec::ByteReader header(bytes.data() + sizeof(kMagic), kHeaderSize - sizeof(kMagic));
  const uint32_t version = header.get<uint32_t>();
  const uint64_t size = header.get<uint64_t>();
  const uint64_t sum = header.get<uint64_t>();
  if (version != kVersion)
    return Rejection{"format version " + std::to_string(version) + ", expected " + std::to_string(kVersion), false};
  if (bytes.size() - kHeaderSize != size)
    return Rejection{"truncated: header says " + std::to_string(size) + " payload bytes, file has " +
                         std::to_string(bytes.size() - kHeaderSize),
                     true};
  const char* body = bytes.data() + kHeaderSize;
  if (codec::checksum(body, size) != sum) return Rejection{"checksum mismatch (corrupt bytes)", true};
  try {
    codec::ByteReader r(body, size);
    if (r.get_string() != key) return Rejection{"made for other load options", false};
    const uint64_t count = r.get<uint64_t>();
    if (count > size) throw Error("file count is implausible");
    std::vector<FileStamp> recorded(count);
    for (auto& s : recorded) {
      s.path = r.get_string();
      s.size = r.get<uint64_t>();
      s.mtime = r.get<int64_t>();
    }
    if (recorded != current) {
      std::set<std::string> before, after;
      for (const auto& s : recorded) before.insert(s.path);
      for (const auto& s : current) after.insert(s.path);
      for (const auto& s : current)
        if (!before.count(s.path)) return Rejection{"stale: " + s.path + " was added", false};
      for (const auto& s : recorded)
        if (!after.count(s.path)) return Rejection{"stale: " + s.path + " was removed", false};
      for (size_t i = 0; i < current.size(); ++i)
        if (!(recorded[i] == current[i])) return Rejection{"stale: " + current[i].path + " changed", false};
    }
    // Decoded in place: the clip bytes are most of the file, no copy.
    const uint64_t clip_size = r.get<uint64_t>();
    const char* clip_bytes = r.take(clip_size);
    std::vector<Clip> clips = decode_clips(clip_bytes, clip_size);
    if (!r.done()) throw Error("bytes after the clips");
    return clips;
  } catch (const Error& e) {
    return Rejection{std::string("corrupt payload: ") + e.what(), true};
  }
}

}  // namespace

fs::path default_cache_dir() {
  auto env = [](const char* name) -> const char* {
    const char* v = std::getenv(name);
    return v && *v ? v : nullptr;
  };
  if (const char* dir = env("FUNPHASE_CACHE_DIR")) return dir;
  if (const char* xdg = env("XDG_CACHE_HOME")) return fs::path(xdg) / "funphase";
  if (const char* home = env("HOME")) return fs::path(home) / ".cache" / "funphase";
  return fs::temp_directory_path() / "funphase-cache";
}

fs::path cache_file_for(const fs::path& path, const LoadOptions& options, const fs::path& dir) {
  const std::string key = cache_key(path, options);
  std::ostringstream name;
  name << "clips-" << std::hex << std::setw(16) << std::setfill('0') << codec::checksum(key.data(), key.size())
       << ".bin";
  return dir / name.str();
}

CachedClips load_clips_cached(const fs::path& path, const LoadOptions& options, const CacheOptions& cache) {
  CachedClips result;
  if (!cache.enabled || path == "synthetic" || options.format == DatasetFormat::Synthetic) {
    result.clips = load_clips(path, options);
    result.rebuild_reason = "cache disabled";
    return result;
  }
  std::error_code ec;
  if (!fs::exists(path, ec)) throw Error(path.string() + ": no such file or folder");
  const fs::path dir = cache.dir.empty() ? default_cache_dir() : cache.dir;
  const std::string key = cache_key(path, options);
  result.cache_file = cache_file_for(path, options, dir);
  const std::vector<FileStamp> current = input_files(path);

  auto cached = read_cache(result.cache_file, key, current);
  if (auto* clips = std::get_if<std::vector<Clip>>(&cached)) {
    result.clips = std::move(*clips);
    result.from_cache = true;
    return result;
  }
  const Rejection& why = std::get<Rejection>(cached);
  result.rebuild_reason = why.reason;
  auto warn = [&](const std::string& message) {
    if (!cache.warnings) return;
    if (cache.warn) cache.warn(message);
    else std::cerr << "funphase: warning: " << message << "\n";
  };
  if (why.corrupt) warn("rejected cache " + result.cache_file.string() + ": " + why.reason + "; rebuilding it");

  result.clips = load_clips(path, options);
  try {
    write_text_atomically(result.cache_file, build_file(key, current, result.clips));
  } catch (const Error& e) {
    warn(std::string("could not write the clip cache: ") + e.what());
  }
  return result;
}

}  // namespace funphase::data
