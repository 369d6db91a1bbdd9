#!/usr/bin/env bash
# Builds the Google Benchmark targets in the build folder $1 (they are not
# part of its default build), then runs every one under $1/bench, writing
# JSON beside the console output in $1/bench-results/. JOBS sets the build's
# parallelism (default: every core).
set -euo pipefail
build=${1:-build}
cmake --build "$build" --target funphase_bench -j"${JOBS:-$(nproc)}"
mkdir -p "$build/bench-results"
shopt -s nullglob
for b in "$build"/bench/bench_*; do
  [ -x "$b" ] || continue
  name=$(basename "$b")
  echo "== $name"
  "$b" --benchmark_out="$build/bench-results/$name.json" --benchmark_out_format=json
done
