#!/usr/bin/env bash
# A rank of a data-parallel group that fails before training (here: its
# --data folder does not exist, as when the ranks' machines hold different
# copies) must not leave the others waiting for the group's timeout: they
# fail at their next collective within moments, and their error says that
# another process stopped. Started as torchrun starts ranks (RANK,
# WORLD_SIZE, MASTER_ADDR, MASTER_PORT), not through --nproc, whose
# launcher would stop the others itself.
#   rank_failure.sh FUNPHASE OUT_DIR
set -u
fp=$1
out=$2
rm -rf "$out"
mkdir -p "$out"
port=$(python3 -c 'import socket; s = socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])')
export WORLD_SIZE=2 MASTER_ADDR=127.0.0.1 MASTER_PORT=$port FUNPHASE_PROCESS_GROUP_TIMEOUT=600
start=$(date +%s)
RANK=0 timeout 120 "$fp" --threads 1 train --config tiny --data synthetic --out "$out/run" --fps 30 --window 30 \
  --stride 10 --steps 20 --batch-size 4 >"$out/rank0.log" 2>&1 &
first=$!
RANK=1 timeout 120 "$fp" --threads 1 train --config tiny --data "$out/no_such_folder" --out "$out/run" --fps 30 \
  --window 30 --stride 10 --steps 20 --batch-size 4 >"$out/rank1.log" 2>&1
code1=$?
wait "$first"
code0=$?
took=$(( $(date +%s) - start ))
echo "rank 0 exited $code0, rank 1 exited $code1, after $took s"
cat "$out/rank0.log" "$out/rank1.log"
fail() { echo "FAILED: $1"; exit 1; }
[ "$code1" -eq 1 ] || fail "rank 1 should exit 1 (its data folder is missing)"
grep -q "no_such_folder" "$out/rank1.log" || fail "rank 1 should name its missing folder"
[ "$code0" -ne 124 ] || fail "rank 0 waited until killed"
[ "$code0" -eq 1 ] || fail "rank 0 should exit 1"
grep -q "another process of the group stopped" "$out/rank0.log" || fail "rank 0 should say another process stopped"
[ "$took" -lt 100 ] || fail "took $took s"
echo "rank failure reaches the group"
