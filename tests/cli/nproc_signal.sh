#!/usr/bin/env bash
# `funphase --nproc 2 train` stopped by SIGTERM mid-run: the launcher passes
# it on, every rank ends, and the launcher exits with 128 + 15 within the
# grace period; then the same with SIGKILL to the launcher: its ranks end on
# their own (PR_SET_PDEATHSIG) instead of waiting for the group's timeout.
#   nproc_signal.sh FUNPHASE OUT_DIR
set -u
fp=$1
out=$2
rm -rf "$out"
mkdir -p "$out"
# The pids (other than $2) whose command line holds "--out $1" (from /proc:
# no procps needed).
ranks_of() {
  local p
  for p in /proc/[0-9]*; do
    [ "${p#/proc/}" = "$2" ] && continue
    tr '\0' '\n' 2>/dev/null <"$p/cmdline" | grep -qx -- "$1" || continue
    tr '\0' '\n' 2>/dev/null <"$p/cmdline" | grep -qx -- "--out" && echo "${p#/proc/}"
  done
}
for sig in TERM KILL; do
  run="$out/run_$sig"
  "$fp" --threads 1 --nproc 2 train --config tiny --data synthetic --out "$run" --fps 30 --window 30 --stride 10 \
    --steps 100000 --batch-size 4 --checkpoint-every 100000 >"$out/$sig.log" 2>&1 &
  launcher=$!
  # Wait until the ranks train (the log has a line), at most 60 s.
  for _ in $(seq 600); do
    [ -s "$run/log.jsonl" ] && break
    sleep 0.1
  done
  if [ ! -s "$run/log.jsonl" ]; then
    echo "SIG$sig: the ranks never started training"; cat "$out/$sig.log"; kill -KILL "$launcher"; exit 1
  fi
  kill "-$sig" "$launcher"
  wait "$launcher"
  code=$?
  # Every rank must be gone within 30 s.
  for _ in $(seq 300); do
    [ -z "$(ranks_of "$run" "$launcher")" ] && break
    sleep 0.1
  done
  left=$(ranks_of "$run" "$launcher")
  if [ -n "$left" ]; then
    echo "SIG$sig: ranks still running: $left"; kill -KILL $left; exit 1
  fi
  if [ "$sig" = TERM ] && [ "$code" -ne 143 ]; then
    echo "SIGTERM: the launcher exited $code, expected 143"; cat "$out/$sig.log"; exit 1
  fi
  echo "SIG$sig: launcher exited $code, no rank left"
done
