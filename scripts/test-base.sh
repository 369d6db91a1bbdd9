#!/usr/bin/env bash
# The torch-free base (core, io) on its own: configured with LibTorch made
# unfindable, built, its tests run, and then every header each of its
# objects included checked for LibTorch's. Debian installs LibTorch's
# headers in /usr/include, so a stray #include <ATen/...> would compile
# here without find_package(Torch); the dependency record catches it.
# Usage: scripts/test-base.sh [BUILD_DIR]   (default build-base; JOBS, GENERATOR)
set -euo pipefail
cd "$(dirname "$0")/.."
dir=${1:-build-base}
jobs=${JOBS:-$(nproc)}
generator=${GENERATOR:-$(command -v ninja >/dev/null 2>&1 && echo Ninja || echo "Unix Makefiles")}

# A folder configured before keeps its generator (as the Makefile's do).
[[ -f "$dir/CMakeCache.txt" ]] && generator_flag=() || generator_flag=(-G "$generator")
cmake -S . -B "$dir" "${generator_flag[@]}" -DCMAKE_BUILD_TYPE=Release \
  -DFUNPHASE_TORCH=OFF -DCMAKE_DISABLE_FIND_PACKAGE_Torch=ON
cmake --build "$dir" -j"$jobs"
(cd "$dir" && ctest --output-on-failure -j"$jobs")

# Every header of every object: ninja keeps them in its log, make beside
# each object (.o.d).
if [[ -f "$dir/build.ninja" ]]; then
  deps=$(ninja -C "$dir" -t deps)
else
  deps=$(find "$dir" -name '*.o.d' -exec cat {} +)
fi
if [[ -z "$deps" ]]; then
  echo "test-base: no dependency record in $dir: cannot check the headers" >&2
  exit 1
fi
# The project's own files first out: a checkout under a folder named torch
# would match.
source_dir=$(pwd -P)
torch_headers=$(grep -v -F "$source_dir/" <<<"$deps" | grep -E '/(ATen|c10|torch|caffe2)/' | sort -u || true)
if [[ -n "$torch_headers" ]]; then
  echo "test-base: the torch-free base includes LibTorch headers:" >&2
  echo "$torch_headers" | head -20 >&2
  exit 1
fi
echo "test-base: core and io built and tested without LibTorch; no LibTorch header included"
