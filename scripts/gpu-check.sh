#!/usr/bin/env bash
# The GPU check: for a machine with an NVIDIA GPU and PyTorch 2.x (CUDA)
# installed for $PYTHON (default python3). Builds funphase against that
# PyTorch's LibTorch with its CUDA libraries linked (cmake/torch_wheel.cmake,
# FUNPHASE_TORCH_WHEEL_CUDA=ON) in the build folder $1 (default build-gpu),
# runs the test suite, then times training steps of the small and paper
# presets on the GPU beside the CPU, and writes everything it prints to
# $1/gpu-check.txt as well. Exit status: non-zero when the build, a test or a
# timed run fails, or when PyTorch sees no CUDA device.
#
#   PYTHON=/path/to/venv/bin/python scripts/gpu-check.sh [BUILD]
#
# Not yet run on a GPU: the machines this project is developed on have none.
set -euo pipefail
build=${1:-build-gpu}
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
python=${PYTHON:-python3}
mkdir -p "$build"
build="$(cd "$build" && pwd)"
exec > >(tee "$build/gpu-check.txt") 2>&1

echo "gpu-check: $(date -u +%FT%TZ) on $(hostname)"
"$python" - <<'PY'
import sys, torch
print("gpu-check: torch %s, CUDA %s, device: %s" % (torch.__version__, torch.version.cuda,
      torch.cuda.get_device_name(0) if torch.cuda.is_available() else "none"))
sys.exit(0 if torch.cuda.is_available() else 3)
PY
command -v nvidia-smi >/dev/null 2>&1 && nvidia-smi --query-gpu=name,memory.total,driver_version --format=csv,noheader
wheel=$("$python" -c "import os, torch; print(os.path.dirname(torch.__file__))")

generator=Ninja
command -v ninja >/dev/null 2>&1 || generator="Unix Makefiles"
[ -f "$build/CMakeCache.txt" ] || cmake -S "$here" -B "$build" -G "$generator" -DCMAKE_BUILD_TYPE=Release \
  -DFUNPHASE_TORCH_WHEEL="$wheel" -DFUNPHASE_TORCH_WHEEL_CUDA=ON -DFUNPHASE_PEER_PYTHON="$python" \
  -DFUNPHASE_BUILD_BENCH=OFF
start=$(date +%s)
cmake --build "$build" -j"${JOBS:-$(nproc)}"
echo "gpu-check: build took $(( $(date +%s) - start )) s"
start=$(date +%s)
(cd "$build" && ctest --output-on-failure -j"${JOBS:-$(nproc)}")
echo "gpu-check: ctest took $(( $(date +%s) - start )) s"

# Training step time: `funphase train` on synthetic bipeds (a log line every
# 10 steps): the median step_time_s of the logged steps after the tenth.
fp="$build/bin/funphase"
runs="$build/gpu-check-runs"
rm -rf "$runs"
mkdir -p "$runs"
median_step() {
  "$python" - "$1/log.jsonl" <<'PY'
import json, statistics, sys
rows = [json.loads(l) for l in open(sys.argv[1]) if l.strip()]
times = [r["step_time_s"] for r in rows if "step_time_s" in r and r.get("step", 0) > 10]
print("%.4f" % statistics.median(times) if times else "nan")
PY
}
printf "| preset | batch | device | threads | s / step |\n|---|---:|---|---:|---:|\n"
for spec in "small 16 60" "paper 32 30"; do
  read -r preset batch steps <<<"$spec"
  for device in cuda cpu; do
    threads=1
    [ "$device" = cpu ] && [ "$preset" = paper ] && threads=$(nproc)
    [ "$device" = cpu ] && [ "$preset" = paper ] && steps=25
    out="$runs/${preset}_${device}"
    "$fp" --threads "$threads" train --config "$preset" --data synthetic --out "$out" --fps 60 --window 60 \
      --steps "$steps" --batch-size "$batch" --val-every 0 --checkpoint-every 0 \
      --device "$device" >"$out.log" 2>&1 || { echo "gpu-check: $preset on $device failed:"; tail -5 "$out.log"; exit 1; }
    printf "| %s | %s | %s | %s | %s |\n" "$preset" "$batch" "$device" "$threads" "$(median_step "$out")"
  done
done
echo "gpu-check: done"
