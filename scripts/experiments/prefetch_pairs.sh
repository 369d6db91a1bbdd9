#!/usr/bin/env bash
# --prefetch on against off (docs/performance.md): PAIRS pairs of 200-step
# trainings on Bandai Namco (30 fps, batch 16, stride 1, seed 0, one thread),
# on then off, back to back so that the machine's drift hits both alike.
# Prints the time per step over all steps (metrics.json's
# train_windows_per_second: validation and checkpoints excluded) and stops
# with an error if the two did not train to the same final loss.
#   scripts/experiments/prefetch_pairs.sh FUNPHASE WORK PAIRS [train options...]
# e.g. ... build/bin/funphase /tmp/pf 4 --model deepphase --config deepphase_small --mirror 0.5 --speed-augment 0.1
# DATA: the Bandai Namco folder (../shared/data/bandai_namco by default).
set -euo pipefail
fp=$(realpath "$1")
mkdir -p "$2"
work=$(realpath "$2")
pairs=$3
shift 3
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
data=$(realpath "${DATA:-$here/../shared/data/bandai_namco}")
for i in $(seq "$pairs"); do
  for mode in on off; do
    out="$work/pair${i}_$mode"
    rm -rf "$out"
    "$fp" --threads 1 train --data "$data" --fps 30 --out "$out" --steps 200 --batch-size 16 --val-every 100000 \
      --checkpoint-every 100000 --stride 1 --seed 0 "$@" --prefetch "$mode" >"$out.log" 2>&1
  done
  python3 - "$work/pair${i}" "$i" <<'PY'
import json, sys
prefix, pair = sys.argv[1:]
losses = {}
for mode in ("on", "off"):
    run = f"{prefix}_{mode}"
    batch = json.load(open(run + "/config.json"))["train"]["batch_size"]
    metrics = json.load(open(run + "/metrics.json"))
    losses[mode] = [json.loads(l) for l in open(run + "/log.jsonl") if l.startswith("{")][-1]["loss"]
    print(f"pair {pair} --prefetch {mode}: {1000 * batch / metrics['train_windows_per_second']:.2f} ms/step, "
          f"final loss {losses[mode]:.6f}")
if losses["on"] != losses["off"]:
    sys.exit(f"pair {pair}: the final losses differ ({losses['on']} against {losses['off']})")
PY
done
