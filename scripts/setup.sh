#!/usr/bin/env bash
# Installs the Debian 12 packages funphase needs, if any are missing.
# Idempotent and quiet when everything is present. Run as root (or with sudo).
set -euo pipefail

packages=(
  cmake g++ make pkg-config
  libtorch-dev            # LibTorch 1.13 (C++ API)
  libopenblas0-pthread    # without it libtorch falls back to the reference BLAS (~25x slower matmul)
  libjemalloc-dev         # allocator that keeps freed tensor pages: 2-3x faster training steps here
  nlohmann-json3-dev libcli11-dev
  libgtest-dev libgmock-dev libbenchmark-dev
)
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
[ ${#missing[@]} -eq 0 ] && exit 0

echo "setup: installing ${missing[*]}"
sudo_cmd=()
if [ "$(id -u)" -ne 0 ]; then sudo_cmd=(sudo); fi
export DEBIAN_FRONTEND=noninteractive
"${sudo_cmd[@]}" apt-get update -qq
"${sudo_cmd[@]}" apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
echo "setup: done"
