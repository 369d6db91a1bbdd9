#!/usr/bin/env bash
# Weights that travel (issue: LibTorch 2.x): each of two build trees, one
# against Debian's LibTorch 1.13 and one against a PyTorch 2.x wheel, encodes
# a synthetic jog with the other tree's tiny CLI-test run (its
# checkpoint.safetensors) and must give the other tree's own encoding of it,
# to float round-off. Both trees must have run their suites (make test,
# make test-torch2): the runs are the cli_run fixtures under
# tests/cli/cli_out. Exits 1 on a mismatch, 77 when a tree or its run is missing.
#   scripts/cross-version-check.sh BUILD_1_13 BUILD_2X
set -euo pipefail
a=${1:-build}
b=${2:-build-torch2}
python=${PYTHON:-python3}
for tree in "$a" "$b"; do
  if [ ! -x "$tree/bin/funphase" ] || [ ! -f "$tree/tests/cli/cli_out/run/checkpoint.safetensors" ] ||
     [ ! -f "$tree/tests/cli/cli_out/jog_phases.json" ]; then
    echo "cross-version: $tree has no funphase binary or no CLI-test run; skipped"
    exit 77
  fi
done
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
jog="$a/tests/cli/cli_out/jog.bvh"
status=0
check() {  # reader_tree writer_tree
  local reader=$1 writer=$2
  "$reader/bin/funphase" encode "$writer/tests/cli/cli_out/run" "$jog" --out "$out/enc.json" >/dev/null
  "$python" - "$out/enc.json" "$writer/tests/cli/cli_out/jog_phases.json" "$reader" "$writer" <<'PY' || status=1
import json, sys
def numbers(x):
    if isinstance(x, bool) or x is None or isinstance(x, str):
        return
    if isinstance(x, (int, float)):
        yield float(x)
    elif isinstance(x, dict):
        for k in sorted(x):
            if k != "source":
                yield from numbers(x[k])
    elif isinstance(x, list):
        for v in x:
            yield from numbers(v)
read, own = (list(numbers(json.load(open(p)))) for p in sys.argv[1:3])
if len(read) != len(own):
    sys.exit(f"cross-version: {sys.argv[3]} read {sys.argv[4]}'s run into {len(read)} numbers, its own encoding has {len(own)}")
worst = max((abs(p - q) / max(1.0, abs(q)) for p, q in zip(read, own)), default=0.0)
print(f"cross-version: {sys.argv[3]} reading {sys.argv[4]}'s weights: {len(read)} numbers, largest difference {worst:.2e}")
sys.exit(1 if worst > 1e-4 else 0)
PY
}
check "$b" "$a"
check "$a" "$b"
exit $status
