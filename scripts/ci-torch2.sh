#!/usr/bin/env bash
# CI's second tree: the suite against a PyTorch 2.x wheel's LibTorch
# (scripts/test-torch2.sh), with the wheel pinned so that a new PyPI release
# cannot turn main red overnight. Where the wheel cannot be had (no route to
# PyPI, too little disk for its ~5 GB) it says so and skips; a build or test
# failure fails.
# Then each tree reads the other's weights (scripts/cross-version-check.sh).
#   scripts/ci-torch2.sh [BUILD [BUILD_1_13]]      (TORCH_SPEC overrides the pin)
set -euo pipefail
build=${1:-build-torch2}
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
spec=${TORCH_SPEC:-torch==2.15.0}
python=${PYTHON:-python3}
need_gb=12  # the wheel (~5 GB) and its build tree
# Written once pip has finished: an install cut short (CI stopped while pip
# ran) can still import torch without its headers or CMake files.
installed="$build/venv/.funphase-wheel-installed"

skip() {
  echo "ci-torch2: skipped: $1"
  exit 0
}

prepare() {
  mkdir -p "$build"
  [ -f "$installed" ] && "$build/venv/bin/python" -c "import torch" >/dev/null 2>&1 && return 0
  local free_gb
  free_gb=$(df -Pk "$build" | awk 'NR == 2 { print int($4 / 1048576) }')
  if [ "$free_gb" -lt "$need_gb" ]; then
    skip "${free_gb} GB free beside $build, the wheel and its tree need about ${need_gb} GB"
  fi
  if [ ! -x "$build/venv/bin/python" ] && ! "$python" -m venv "$build/venv"; then
    rm -rf "$build/venv"
    skip "$python cannot make a virtual environment (python3-venv)"
  fi
  echo "ci-torch2: pip install $spec"
  if ! "$build/venv/bin/pip" install -q "$spec" numpy; then
    skip "pip could not install $spec (no route to PyPI?)"
  fi
  touch "$installed"
}

prepare
start=$(date +%s)
# Without the phase known answers (label known-answer), which train models
# for minutes: the 1.13 tree has just run them on the same code, and
# `make test-torch2` still runs them against the wheel (it turns them on
# again in the same folder). Nor are they compiled here (KNOWN_ANSWERS=OFF).
TORCH_SPEC="$spec" CTEST_FLAGS="-LE known-answer" KNOWN_ANSWERS=OFF "$here/scripts/test-torch2.sh" "$build"
echo "ci-torch2: LibTorch 2.x tree built and tested in $(( $(date +%s) - start )) s"
# Weights across the two trees, both ways (the 1.13 tree: $2, default build).
status=0
"$here/scripts/cross-version-check.sh" "${2:-build}" "$build" || status=$?
[ "$status" -eq 0 ] || [ "$status" -eq 77 ] || exit "$status"
