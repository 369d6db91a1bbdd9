#!/usr/bin/env bash
# Builds and tests funphase against the current PyTorch 2.x wheel from PyPI,
# in its own build folder $1 (default build-torch2), beside the Debian 1.13
# tree: the wheel goes into a virtual environment $1/venv (never
# system-wide), the tree is configured with FUNPHASE_TORCH_WHEEL pointing at
# the wheel's torch package (cmake/torch_wheel.cmake), and the whole suite
# runs on the CPU. TORCH_SPEC picks another wheel ("torch==2.9.1") for a new
# build folder (an existing one keeps its wheel and configuration, but for
# KNOWN_ANSWERS below); PYTHON
# the interpreter that makes the venv (python3 on PATH; Debian's needs
# python3-venv). The Python peer tests (label peer) use the venv's torch.
set -euo pipefail
build=${1:-build-torch2}
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
python=${PYTHON:-python3}
spec=${TORCH_SPEC:-torch}
mkdir -p "$build"
build="$(cd "$build" && pwd)"
"$here/scripts/setup.sh"
if [ ! -x "$build/venv/bin/python" ]; then
  echo "test-torch2: creating $build/venv with $("$python" --version 2>&1)"
  "$python" -m venv "$build/venv"
fi
# One import of torch (seconds: it loads the wheel's 1 GB of libraries) says
# whether the venv has a working torch, its version and its folder.
torch_info() {
  "$build/venv/bin/python" -c "import os, torch; print(torch.__version__, os.path.dirname(torch.__file__))"
}
if ! info=$(torch_info 2>/dev/null); then
  echo "test-torch2: pip install $spec (the CUDA wheel and its runtime libraries, a few GB)"
  "$build/venv/bin/pip" install -q "$spec" numpy
  info=$(torch_info)
fi
version=${info%% *}
wheel=${info#* }
echo "test-torch2: LibTorch $version at $wheel"
generator=Ninja
command -v ninja >/dev/null 2>&1 || generator="Unix Makefiles"
# KNOWN_ANSWERS=OFF leaves the phase known-answer tests out (CI's run,
# scripts/ci-torch2.sh); the default builds them. It is applied to an
# existing folder too, so that one build-torch2/ serves both; CMAKE_FLAGS
# only at first configure.
known_answers=${KNOWN_ANSWERS:-ON}
if [ -f "$build/CMakeCache.txt" ]; then
  grep -q "^FUNPHASE_KNOWN_ANSWER_TESTS:BOOL=$known_answers\$" "$build/CMakeCache.txt" ||
    cmake "$build" -DFUNPHASE_KNOWN_ANSWER_TESTS="$known_answers"
else
  cmake -S "$here" -B "$build" -G "$generator" -DCMAKE_BUILD_TYPE=Release \
    -DFUNPHASE_TORCH_WHEEL="$wheel" -DFUNPHASE_PEER_PYTHON="$build/venv/bin/python" \
    -DFUNPHASE_KNOWN_ANSWER_TESTS="$known_answers" ${CMAKE_FLAGS:-}
fi
cmake --build "$build" -j"${JOBS:-$(nproc)}"
# CTEST_FLAGS: more ctest arguments (CI passes "-LE known-answer", docs/building.md).
cd "$build" && ctest --output-on-failure -j"${JOBS:-$(nproc)}" ${CTEST_FLAGS:-}
