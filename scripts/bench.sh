#!/usr/bin/env bash
# Builds the Google Benchmark targets in the build folder $1 (they are not
# part of its default build), then runs every one under $1/bench, writing
# JSON beside the console output in $1/bench-results/. JOBS sets the build's
# parallelism (default: every core). Then times the Python peer
# (bench/python_peer) on the same work and prints C++ / Python ratios from
# this one run; without a Python that has torch it says so and skips that.
set -euo pipefail
build=${1:-build}
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cmake --build "$build" --target funphase_bench -j"${JOBS:-$(nproc)}"
mkdir -p "$build/bench-results"
shopt -s nullglob
for b in "$build"/bench/bench_*; do
  [ -x "$b" ] || continue
  name=$(basename "$b")
  echo "== $name"
  "$b" --benchmark_out="$build/bench-results/$name.json" --benchmark_out_format=json
done

# The peer runs under the allocator and options the funphase binaries link
# (apps/funphase/jemalloc_config.cpp), so the ratio is not an allocator's.
python=${FUNPHASE_PEER_PYTHON:-/usr/bin/python3}
[ -x "$python" ] || python=python3
echo "== python peer ($python)"
jemalloc=/usr/lib/x86_64-linux-gnu/libjemalloc.so.2
preload=()
[ -f "$jemalloc" ] && preload=(env LD_PRELOAD="$jemalloc" MALLOC_CONF=dirty_decay_ms:60000,muzzy_decay_ms:0)
status=0
"${preload[@]}" "$python" "$here/bench/python_peer/bench_peer.py" "$build/bench-results/python_peer.json" || status=$?
if [ "$status" -eq 0 ]; then
  "$python" "$here/bench/python_peer/ratios.py" "$build/bench-results/bench_nn.json" \
    "$build/bench-results/python_peer.json" | tee "$build/bench-results/ratios.md"
elif [ "$status" -ne 77 ]; then
  exit "$status"
fi

# Data-parallel training on this machine (funphase --nproc) against one
# process, same windows per step, in this one run.
echo "== data-parallel training (scripts/bench-data-parallel.sh)"
"$here/scripts/bench-data-parallel.sh" "$build" 200 | tee "$build/bench-results/data_parallel.md"
