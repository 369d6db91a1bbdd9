#!/usr/bin/env bash
# kill_resume.sh FUNPHASE DIGEST WORK KILL_AT_STEP COMMAND ARGS...
#
# The exact-resume property with a real process and a real SIGKILL: runs
# `funphase COMMAND ARGS --out WORK/straight` to the end; runs it again into
# WORK/killed, kills it with SIGKILL once its log shows step KILL_AT_STEP
# (plus a random few milliseconds, so the kill lands anywhere: inside a step,
# a log line or a checkpoint write), then resumes it with --resume. The
# resumed run's weights must equal the straight run's bit for bit (DIGEST is
# tests/faults/checkpoint_digest), its log must list the same steps, and every
# JSON file the killed run left must parse. Exit 0 on success; a message and
# exit 1 otherwise.
set -u
fp=$1 digest=$2 work=$3 kill_at=$4
shift 4
rm -rf "$work" && mkdir -p "$work"
fail() { echo "kill_resume: $*" >&2; exit 1; }

"$fp" --threads 1 "$@" --out "$work/straight" > "$work/straight.txt" 2>&1 || fail "straight run failed: $(tail -n 3 "$work/straight.txt")"

"$fp" --threads 1 "$@" --out "$work/killed" > "$work/killed.txt" 2>&1 &
pid=$!
# Wait (up to 5 minutes) for the log to reach the step, then a random 0-49 ms more.
reached=0
for _ in $(seq 1 30000); do
  if grep -q "\"step\":$kill_at[,}]" "$work/killed/log.jsonl" 2>/dev/null; then reached=1; break; fi
  kill -0 $pid 2>/dev/null || break
  sleep 0.01
done
[[ $reached == 1 ]] || { kill -9 $pid 2>/dev/null; fail "the run never logged step $kill_at: $(tail -n 3 "$work/killed.txt")"; }
sleep "$(printf '0.%03d' $((RANDOM % 50)))"
kill -0 $pid 2>/dev/null || fail "the run finished before it could be killed after step $kill_at (make the run longer)"
kill -9 $pid
wait $pid 2>/dev/null
[[ -f "$work/killed/checkpoint.pt" ]] || fail "no checkpoint survived the kill"

# Nothing the kill left may be unreadable: every JSON parses (node comes with
# the viewer's set-up; python3 where it is not there).
parses() {
  if command -v node >/dev/null; then node -e 'JSON.parse(require("fs").readFileSync(process.argv[1], "utf8"))' "$1"
  else python3 -c 'import json, sys; json.load(open(sys.argv[1]))' "$1"; fi
}
for f in "$work"/killed/*.json; do
  parses "$f" 2>/dev/null || fail "$f does not parse after the kill"
done
# The resume must load what the kill left (a truncated checkpoint would not).
"$fp" --threads 1 "${@:1:1}" --out "$work/killed" --resume > "$work/resumed.txt" 2>&1 ||
  fail "resume failed: $(tail -n 3 "$work/resumed.txt")"

straight=$("$digest" "$work/straight/checkpoint.pt") || fail "cannot read the straight run's checkpoint"
resumed=$("$digest" "$work/killed/checkpoint.pt") || fail "cannot read the resumed run's checkpoint"
[[ "$straight" == "$resumed" ]] || fail "the resumed run's weights differ: $resumed, uninterrupted: $straight"
steps() { grep -o '"step":[0-9]*' "$1" | tr '\n' ' '; }
[[ "$(steps "$work/straight/log.jsonl")" == "$(steps "$work/killed/log.jsonl")" ]] ||
  fail "the resumed log lists other steps: $(steps "$work/killed/log.jsonl") vs $(steps "$work/straight/log.jsonl")"
echo "kill_resume: killed after step $kill_at, resumed; $resumed, as the uninterrupted run"
