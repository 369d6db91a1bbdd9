#!/usr/bin/env bash
# The autoencoder fidelity study (docs/fidelity.md): one Bandai Namco
# autoencoder run per recipe, 30 fps, 1-s windows, the small preset, seed 0,
# the same steps and batch for every row; then Table 1 with the PCA floor on
# the held-out clips. Two runs at a time, one thread each (docs/training.md).
#
#   scripts/experiments/fidelity.sh [BUILD] [STEPS] [OUT]
#
# Needs ../shared/data/bandai_namco. Each run takes about 7-12 minutes per
# 4000 steps on one core of the 2-core dev machine.
set -euo pipefail
build=${1:-build}
steps=${2:-4000}
out=${3:-runs/fidelity}
bin="$build/bin/funphase"
data=${FUNPHASE_BANDAI:-../shared/data/bandai_namco}
mkdir -p "$out"
at_time="$out/small_at_time.json"
sed 's/"preset": "small"/"preset": "small_at_time", "latent_at_query_time": true/' configs/small.json > "$at_time"

# name | config | flags, each row one change from the row it names in docs/fidelity.md
recipes=(
  "A_paper_lr1e-3|small|--lr 1e-3 --w-fk 0.5 --input-whole 0"
  "B_fk50|small|--lr 1e-3 --w-fk 50 --input-whole 0"
  "C_fk50_whole|small|--lr 1e-3 --w-fk 50 --input-times 1"
  "D_fk50_continuous|small|--lr 1e-3 --w-fk 50 --input-whole 0 --continuous-times 1"
  "E_whole_at_time|$at_time|--lr 1e-3 --w-fk 50 --input-times 1"
  "F_whole_continuous|small|--lr 1e-3 --w-fk 50 --input-times 1 --continuous-times 1"
  "G_half_whole_continuous|small|--lr 1e-3 --w-fk 50 --input-times 0.1 --input-whole 0.5 --continuous-times 1"
  "DP_deepphase|small|--model deepphase --lr 1e-3"
)
run_one() {
  IFS='|' read -r name config flags <<<"$1"
  [ -f "$out/$name/metrics.json" ] && return 0
  if [ -f "$out/$name/checkpoint.pt" ]; then  # an interrupted run: continue it exactly
    "$bin" --threads 1 train --out "$out/$name" --resume >> "$out/$name.log" 2>&1
    return
  fi
  # shellcheck disable=SC2086
  "$bin" --threads 1 train --config "$config" --data "$data" --fps 30 --out "$out/$name" --steps "$steps" \
    --batch-size 16 --val-every 500 --checkpoint-every 1000 --seed 0 $flags > "$out/$name.log" 2>&1
}
for ((i = 0; i < ${#recipes[@]}; i += 2)); do
  run_one "${recipes[i]}" & first=$!
  second=""
  if [ $((i + 1)) -lt ${#recipes[@]} ]; then run_one "${recipes[i + 1]}" & second=$!; fi
  wait "$first" || { echo "fidelity: ${recipes[i]%%|*} failed, see its log" >&2; exit 1; }
  if [ -n "$second" ]; then
    wait "$second" || { echo "fidelity: ${recipes[i + 1]%%|*} failed, see its log" >&2; exit 1; }
  fi
done
runs=()
for r in "${recipes[@]}"; do runs+=("$out/${r%%|*}"); done
"$bin" --threads 1 eval --data "$data" --runs "${runs[@]}" --split test --out "$out/eval"
