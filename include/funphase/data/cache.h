// A binary cache of the parsed clips of a dataset folder, so that a second
// load skips BVH parsing.
//
// Location: CacheOptions::dir, else $FUNPHASE_CACHE_DIR, else
// $XDG_CACHE_HOME/funphase, else ~/.cache/funphase (never the data folder,
// which may be read-only). One file per (absolute path, load options),
// named clips-<hash>.bin.
//
// Validity: the cache records path, size and modification time of every
// input file (the BVH files, label JSON, cfg lists, style_names.txt, PAN
// split lists); any change, addition or removal rebuilds it. The file starts
// with a magic string, a format version, the payload size and a checksum of
// the payload; a corrupt or truncated cache is rejected with a warning on
// stderr naming it and the reason, and rebuilt. Writes are atomic.
#pragma once

#include <cstdint>
#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include "funphase/data/clip.h"
#include "funphase/data/loaders.h"

namespace funphase::data {

struct CacheOptions {
  std::filesystem::path dir;  // empty: default_cache_dir()
  bool enabled = true;        // false: always parse, never read or write a cache
  bool warnings = true;       // false: no warnings at all
  // Where a warning goes (a rejected cache, a cache that could not be
  // written); empty: "funphase: warning: ..." on stderr.
  std::function<void(const std::string&)> warn;
};

// $FUNPHASE_CACHE_DIR, else $XDG_CACHE_HOME/funphase, else $HOME/.cache/funphase,
// else <temp dir>/funphase-cache.
std::filesystem::path default_cache_dir();

struct CachedClips {
  std::vector<Clip> clips;
  bool from_cache = false;          // true when read from a valid cache
  std::string rebuild_reason;       // why the cache was (re)built: "no cache", "stale: ...", "corrupt: ..."
  std::filesystem::path cache_file; // the cache used or written ("" when disabled or synthetic)
};

// load_clips(path, options), through the cache. A cache that cannot be
// written (read-only folder) only costs a warning. The synthetic set is
// generated, never cached.
CachedClips load_clips_cached(const std::filesystem::path& path, const LoadOptions& options,
                              const CacheOptions& cache = {});

// The cache file for (path, options) in `dir`.
std::filesystem::path cache_file_for(const std::filesystem::path& path, const LoadOptions& options,
                                     const std::filesystem::path& dir);

// Serialisation used by the cache, exposed for tests: bytes -> clips is the
// exact inverse of clips -> bytes. decode throws funphase::Error on any
// inconsistency.
std::string encode_clips(const std::vector<Clip>& clips);
std::vector<Clip> decode_clips(const std::string& bytes);
std::vector<Clip> decode_clips(const char* bytes, size_t size);

}  // namespace funphase::data
