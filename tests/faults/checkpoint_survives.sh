#!/usr/bin/env bash
# checkpoint_survives.sh FUNPHASE DIGEST WORK
#
# The checkpoint a run already has survives the two ways a later step can go
# wrong, with real processes:
#   1. a full disk while the next checkpoint is written (here a file-size
#      limit below the checkpoint's size: the write fails with EFBIG, as on a
#      full disk, SIGXFSZ ignored);
#   2. a learning rate that overflows the weights (set in the run's
#      config.json before a resume: --resume takes the rest of its options
#      from there).
# Each must stop the process with an error that says what happened, leave the
# previous checkpoint as it was bit for bit (DIGEST is
# tests/faults/checkpoint_digest) and no temporary file, and the run must
# resume from it afterwards. Exit 0 on success; a message and exit 1 otherwise.
set -u
fp=$1 digest=$2 work=$3
rm -rf "$work" && mkdir -p "$work"
run=$work/run
fail() { echo "checkpoint_survives: $*" >&2; exit 1; }
# failed_alike WHAT LOG PATTERN DIGEST: the run whose output is LOG failed
# (exit status in $rc) with PATTERN in its output, the checkpoint still has
# DIGEST, and no temporary file is left.
failed_alike() {
  local what=$1 log=$2 pattern=$3 before=$4 left
  [[ $rc != 0 ]] || fail "$what: the run ended without an error"
  grep -q "$pattern" "$log" || fail "$what: the error does not match '$pattern': $(tail -n 3 "$log")"
  [[ "$("$digest" "$run/checkpoint.pt")" == "$before" ]] || fail "$what: the checkpoint before it changed"
  left=$(find "$run" -name '*.tmp.*')
  [[ -z "$left" ]] || fail "$what: a temporary file was left: $left"
}

"$fp" --threads 1 train --config tiny --data synthetic --fps 30 --window 30 --batch-size 8 --val-every 100 \
  --checkpoint-every 10 --seed 5 --steps 20 --out "$run" > "$work/first.txt" 2>&1 ||
  fail "the first run failed: $(tail -n 3 "$work/first.txt")"
at20=$("$digest" "$run/checkpoint.pt") || fail "cannot read the first checkpoint"

# 1. A full disk at the step-30 checkpoint: the limit (in KiB) is half the
# checkpoint's size, far above the log's and config.json's.
limit=$(( $(stat -c %s "$run/checkpoint.pt") / 2048 ))
(trap '' XFSZ; ulimit -f "$limit"; exec "$fp" --threads 1 train --out "$run" --resume --steps 40) > "$work/full.txt" 2>&1
rc=$?
failed_alike "a full disk" "$work/full.txt" "checkpoint\.pt: write failed" "$at20"
"$fp" --threads 1 train --out "$run" --resume --steps 40 > "$work/after_full.txt" 2>&1 ||
  fail "the run does not resume after the full disk: $(tail -n 3 "$work/after_full.txt")"
at40=$("$digest" "$run/checkpoint.pt") || fail "cannot read the step-40 checkpoint"
[[ "$at40" == "step 40,"* ]] || fail "the resumed run did not reach step 40: $at40"

# 2. The learning rate raised to 1e30 before the next resume.
python3 - "$run/config.json" <<'EOF' || fail "cannot edit config.json"
import json, sys
path = sys.argv[1]
config = json.load(open(path))
config["train"]["lr"] = 1e30
json.dump(config, open(path, "w"))
EOF
"$fp" --threads 1 train --out "$run" --resume --steps 80 > "$work/overflow.txt" 2>&1
rc=$?
failed_alike "learning rate 1e30" "$work/overflow.txt" "training diverged at step" "$at40"
echo "checkpoint_survives: a failed checkpoint write and a diverged run each left $at40"
