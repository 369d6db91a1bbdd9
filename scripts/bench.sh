#!/usr/bin/env bash
# Runs every Google Benchmark target built under $1/bench, writing JSON beside
# the console output in $1/bench-results/.
set -euo pipefail
build=${1:-build}
mkdir -p "$build/bench-results"
shopt -s nullglob
for b in "$build"/bench/bench_*; do
  [ -x "$b" ] || continue
  name=$(basename "$b")
  echo "== $name"
  "$b" --benchmark_out="$build/bench-results/$name.json" --benchmark_out_format=json
done
