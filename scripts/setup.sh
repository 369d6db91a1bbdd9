#!/usr/bin/env bash
# Installs the Debian 12 packages funphase needs, if any are missing.
# Idempotent and quiet when everything is present. Run as root (or with sudo).
set -euo pipefail

packages=(
  cmake g++ make ninja-build pkg-config
  libtorch-dev            # LibTorch 1.13 (C++ API)
  libopenblas0-pthread    # without it libtorch falls back to the reference BLAS (~25x slower matmul)
  libjemalloc-dev         # allocator that keeps freed tensor pages: 2-3x faster training steps here
  libgloo-dev             # headers of the gloo Debian's libtorch links: c10d process groups (funphase --nproc, torchrun)
  nlohmann-json3-dev libcli11-dev
  libgtest-dev libgmock-dev libbenchmark-dev
  python3-venv            # make test-torch2 puts the PyTorch 2.x wheel in a virtual environment
  python3-torch           # the Python peer (bench/python_peer): same network in PyTorch, checked and timed beside ours
  # Seeing results (docs/viewer.md, docs/plots.md): the viewer's server,
  # stick-figure videos, plots, and the headless browser test.
  libcpp-httplib-dev libcairo2-dev ffmpeg gnuplot-nox chromium
)
# The viewer's JavaScript (three.js, playwright-core) comes from npm. A
# nodejs from elsewhere (e.g. NodeSource, which bundles npm) is kept; Debian's
# own nodejs ships npm as a separate package.
command -v node >/dev/null 2>&1 || packages+=(nodejs)
command -v npm >/dev/null 2>&1 || packages+=(npm)
if [ -n "${FUNPHASE_EXTRA_PACKAGES:-}" ]; then
  # shellcheck disable=SC2206
  packages+=(${FUNPHASE_EXTRA_PACKAGES})
fi

missing=()
for p in "${packages[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done
if [ ${#missing[@]} -gt 0 ]; then
  echo "setup: installing ${missing[*]}"
  sudo_cmd=()
  if [ "$(id -u)" -ne 0 ]; then sudo_cmd=(sudo); fi
  export DEBIAN_FRONTEND=noninteractive
  "${sudo_cmd[@]}" apt-get update -qq
  "${sudo_cmd[@]}" apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
  echo "setup: done"
fi

# web/node_modules from web/package-lock.json, exactly (npm ci), only when it
# is missing or older than the lock file. npm prefers its cache, so this works
# offline once the packages were fetched; if npm cannot get them the viewer
# and its browser test say so (the test is skipped), the build still works.
web="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)/web"
stamp="$web/node_modules/.package-lock.json"
if [ -f "$web/package-lock.json" ] && { [ ! -f "$stamp" ] || [ "$web/package-lock.json" -nt "$stamp" ]; }; then
  echo "setup: npm ci in web/"
  if ! (cd "$web" && npm ci --prefer-offline --no-audit --no-fund --ignore-scripts --loglevel=error >/dev/null); then
    echo "setup: npm ci failed in web/: the viewer will not start and its browser test is skipped" >&2
  fi
fi
