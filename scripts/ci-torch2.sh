#!/usr/bin/env bash
# CI's second tree: the suite against a PyTorch 2.x wheel's LibTorch
# (scripts/test-torch2.sh), with the wheel pinned so that a new PyPI release
# cannot turn main red overnight. Where the wheel cannot be had (no route to
# PyPI, too little disk for its ~5 GB) it says so and skips; a build or test
# failure fails.
# Then each tree reads the other's weights (scripts/cross-version-check.sh).
#   scripts/ci-torch2.sh [BUILD [BUILD_1_13]]      (TORCH_SPEC overrides the pin)
#   scripts/ci-torch2.sh --prepare [BUILD]
# --prepare only makes the venv and installs the wheel (or leaves a
# BUILD/torch2-skip file saying why it cannot); .ci/run starts it in the
# background under `nice` while the 1.13 tree builds, since pip is mostly
# download and unpacking. The full call then finds the wheel in place, or the
# skip file, and goes on from there.
set -euo pipefail
prepare_only=0
if [ "${1:-}" = "--prepare" ]; then
  prepare_only=1
  shift
fi
build=${1:-build-torch2}
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
spec=${TORCH_SPEC:-torch==2.15.0}
python=${PYTHON:-python3}
need_gb=12
skip_file="$build/torch2-skip"

skip() {  # records why the 2.x tree cannot run, for the full call to report
  echo "ci-torch2: skipped: $1" | tee "$skip_file"
  exit 0
}

prepare() {
  mkdir -p "$build"
  rm -f "$skip_file"
  local free_gb
  free_gb=$(df -Pk "$build" | awk 'NR == 2 { print int($4 / 1048576) }')
  if [ "$free_gb" -lt "$need_gb" ]; then
    skip "${free_gb} GB free beside $build, the wheel and its tree need about ${need_gb} GB"
  fi
  if [ ! -x "$build/venv/bin/python" ] && ! "$python" -m venv "$build/venv"; then
    rm -rf "$build/venv"
    skip "$python cannot make a virtual environment (python3-venv)"
  fi
  if ! "$build/venv/bin/python" -c "import torch" >/dev/null 2>&1; then
    echo "ci-torch2: pip install $spec"
    if ! "$build/venv/bin/pip" install -q "$spec" numpy; then
      skip "pip could not install $spec (no route to PyPI?)"
    fi
  fi
}

if [ "$prepare_only" -eq 1 ]; then
  start=$(date +%s)
  prepare
  echo "ci-torch2: the venv with $spec was ready in $(( $(date +%s) - start )) s"
  exit 0
fi
if [ -f "$skip_file" ]; then  # a --prepare call found it cannot run here
  cat "$skip_file"
  exit 0
fi
prepare
start=$(date +%s)
# Without the tests labelled slow (the phase known answers, which train
# models for minutes, and the kill-and-resume fault tests): the 1.13 tree
# has just run them on the same code, and `make test-torch2` still does.
TORCH_SPEC="$spec" CTEST_FLAGS="-LE slow" "$here/scripts/test-torch2.sh" "$build"
echo "ci-torch2: LibTorch 2.x tree built and tested in $(( $(date +%s) - start )) s"
# Weights across the two trees, both ways (the 1.13 tree: $2, default build).
status=0
"$here/scripts/cross-version-check.sh" "${2:-build}" "$build" || status=$?
[ "$status" -eq 0 ] || [ "$status" -eq 77 ] || exit "$status"
