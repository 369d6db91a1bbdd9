#!/usr/bin/env bash
# Training throughput of one process against a data-parallel group on this
# machine (funphase --nproc, c10d Gloo): the small preset, the same windows
# per step in total, one run after another in this one call, so the ratios
# compare like with like. Windows/s is the run's own busy-time figure
# (metrics.json: train_windows_per_second; validation and checkpoints apart).
#   scripts/bench-data-parallel.sh BUILD [STEPS]     (prints a Markdown table)
set -euo pipefail
build=${1:-build}
steps=${2:-200}
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
fp="$build/bin/funphase"
data="$here/../shared/data/bandai_namco"
fps=(--fps 30)
[ -d "$data" ] || data=synthetic
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT

# run NAME GLOBAL_OPTIONS... -- TRAIN_OPTIONS...: trains, prints windows/s.
run() {
  local name=$1
  shift
  local global=()
  while [ "$1" != "--" ]; do global+=("$1"); shift; done
  shift
  "$fp" "${global[@]}" train --config small --data "$data" "${fps[@]}" --out "$out/$name" --steps "$steps" \
    --val-every 1000000 --checkpoint-every 1000000 "$@" >"$out/$name.log" 2>&1
  /usr/bin/env python3 -c 'import json,sys; v = json.load(open(sys.argv[1]))["train_windows_per_second"]; print(f"{v:.1f}")' \
    "$out/$name/metrics.json"
}

echo "data: $data, small preset, $steps steps per run, $(nproc) cores"
one_t1=$(run one_t1 --threads 1 -- --batch-size 16)
one_t2=$(run one_t2 --threads 2 -- --batch-size 16)
two_b8=$(run two_b8 --threads 1 --nproc 2 -- --batch-size 8)
one_b32=$(run one_b32 --threads 1 -- --batch-size 32)
two_b16=$(run two_b16 --threads 1 --nproc 2 -- --batch-size 16)
ratio() { /usr/bin/env python3 -c 'import sys; print(f"{float(sys.argv[1]) / float(sys.argv[2]):.2f}")' "$1" "$2"; }
cat <<TABLE
| configuration | windows per step | windows/s | ÷ one process, one thread, same windows per step |
|---|---:|---:|---:|
| one process, 1 thread | 16 | $one_t1 | 1.00 |
| one process, 2 threads | 16 | $one_t2 | $(ratio "$one_t2" "$one_t1") |
| --nproc 2, 1 thread each, 8 windows each | 16 | $two_b8 | $(ratio "$two_b8" "$one_t1") |
| one process, 1 thread | 32 | $one_b32 | 1.00 |
| --nproc 2, 1 thread each, 16 windows each | 32 | $two_b16 | $(ratio "$two_b16" "$one_b32") |
TABLE
