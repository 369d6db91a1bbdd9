#!/usr/bin/env bash
# A rank of a data-parallel group that fails after joining, before training
# (here: its --data folder does not exist, as when the ranks' machines hold
# different copies), must not leave the others waiting for the group's
# timeout: they fail at their next collective within moments, and their
# error says that another process stopped. Started as torchrun starts ranks
# (RANK, WORLD_SIZE, MASTER_ADDR, MASTER_PORT), not through --nproc, whose
# launcher would stop the others itself.
#   rank_failure.sh FUNPHASE OUT_DIR     (exit 77: skipped, no python3)
set -u
fp=$1
out=$2
command -v python3 >/dev/null || { echo "skipped: no python3 to find a free port"; exit 77; }
fail() { echo "FAILED: $1"; exit 1; }
# One try: exit codes and elapsed seconds in code0, code1, took.
run_pair() {
  rm -rf "$out"
  mkdir -p "$out"
  local port
  port=$(python3 -c 'import socket; s = socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])')
  export WORLD_SIZE=2 MASTER_ADDR=127.0.0.1 MASTER_PORT=$port FUNPHASE_PROCESS_GROUP_TIMEOUT=600
  local start first
  start=$(date +%s)
  RANK=0 timeout -k 10 120 "$fp" --threads 1 train --config tiny --data synthetic --out "$out/run0" --fps 30 \
    --window 30 --stride 10 --steps 20 --batch-size 4 >"$out/rank0.log" 2>&1 &
  first=$!
  RANK=1 timeout -k 10 120 "$fp" --threads 1 train --config tiny --data "$out/no_such_folder" --out "$out/run1" \
    --fps 30 --window 30 --stride 10 --steps 20 --batch-size 4 >"$out/rank1.log" 2>&1
  code1=$?
  wait "$first"
  code0=$?
  took=$(( $(date +%s) - start ))
}
run_pair
# The free port can be taken by another test between the probe and the bind.
if grep -q "cannot join" "$out/rank0.log" "$out/rank1.log"; then
  echo "the port was taken; once more"
  run_pair
fi
echo "rank 0 exited $code0, rank 1 exited $code1, after $took s"
cat "$out/rank0.log" "$out/rank1.log"
[ "$code1" -eq 1 ] || fail "rank 1 should exit 1 (its data folder is missing)"
grep -q "no_such_folder" "$out/rank1.log" || fail "rank 1 should name its missing folder"
[ "$code0" -ne 124 ] && [ "$code0" -ne 137 ] || fail "rank 0 waited until killed"
[ "$code0" -eq 1 ] || fail "rank 0 should exit 1, not $code0"
grep -q "another process of the group stopped" "$out/rank0.log" || fail "rank 0 should say another process stopped"
[ "$took" -lt 100 ] || fail "took $took s"
echo "rank failure reaches the group"
