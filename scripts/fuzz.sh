#!/usr/bin/env bash
# make fuzz: builds the libFuzzer targets of fuzz/ with clang (installing
# clang-14 and its fuzzer runtime from Debian when missing) beside the main
# build $1, seeds a corpus per target, and runs each for FUZZ_SECONDS
# (default 60). Crashes, sanitizer reports, inputs slower than 1 s and
# allocations over the caps all stop a target and count as findings; the
# input that found it is left in build-fuzz/findings/<target>/ (emptied at
# each run; once fixed, keep the input as a unit test of the parser).
# Per-target executions go to build-fuzz/fuzz-summary.txt.
set -euo pipefail
build=${1:-build}
seconds=${FUZZ_SECONDS:-60}
root=$(cd "$(dirname "$0")/.." && pwd)
out="$root/build-fuzz"
data="$root/../shared/data"

if ! command -v clang++-14 >/dev/null || [ ! -e /usr/lib/llvm-14/lib/clang/14.0.6/lib/linux/libclang_rt.fuzzer-x86_64.a ]; then
  sudo_cmd=()
  [ "$(id -u)" -eq 0 ] || sudo_cmd=(sudo)
  "${sudo_cmd[@]}" apt-get update -qq
  DEBIAN_FRONTEND=noninteractive "${sudo_cmd[@]}" apt-get install -y -qq --no-install-recommends clang-14 libclang-rt-14-dev
fi
cmake --build "$build" -j"${JOBS:-$(nproc)}" --target funphase_data funphase_nn funphase_train io_test
cmake -S "$root/fuzz" -B "$out" -DCMAKE_CXX_COMPILER=clang++-14 -DCMAKE_BUILD_TYPE=RelWithDebInfo \
  -DFUNPHASE_BUILD="$(cd "$build" && pwd)" >/dev/null
cmake --build "$out" -j"${JOBS:-$(nproc)}"

# Seeds: the heads of real files (never committed: they stay in build-fuzz),
# the malformed BVH of the error tests, the presets, a two-clip cache
# payload, a two-window phases file.
mkdir -p "$out/corpus/fuzz_bvh" "$out/corpus/fuzz_cache" "$out/corpus/fuzz_config" "$out/corpus/fuzz_phases"
if [ -d "$data" ]; then
  find "$data" -name '*.bvh' | sort | awk 'NR % 25 == 1' | while read -r f; do
    head -c 16384 "$f" > "$out/corpus/fuzz_bvh/$(basename "$f")"
  done
fi
# The inputs the BVH error tests parse (malformed, or over a limit), one file per case.
FUNPHASE_FUZZ_CORPUS="$out/corpus/fuzz_bvh" "$build/tests/io/io_test" --gtest_filter='BvhErrors.*' \
  > "$out/bvh_error_seeds.log" || { tail -n 30 "$out/bvh_error_seeds.log"; exit 1; }
cp "$root"/configs/*.json "$out/corpus/fuzz_config/" 2>/dev/null || true
"$out/cache_seed" "$out/corpus/fuzz_cache/two_clips.bin"
cat > "$out/corpus/fuzz_phases/two_windows.json" <<'JSON'
{"format": "funphase-phases", "version": 1, "fps": 30.0, "frames": 45, "window_frames": 30, "skeleton": 0,
 "windows": [
  {"start_frame": 0, "yaw": 0.5, "origin_x": 1.0, "origin_z": -2.0, "shift": [0.1, -0.25],
   "amplitude": [1.0, 0.5], "frequency": [1.8, 3.6], "offset": [0.0, 0.2]},
  {"start_frame": 15, "yaw": -3.0, "origin_x": 20.5, "origin_z": 7.25, "shift": [0.4, 0.0],
   "amplitude": [0.9, 0.0], "frequency": [1.9, 0.5], "offset": [-0.1, 1e-3]}]}
JSON

: > "$out/fuzz-summary.txt"
status=0
for t in fuzz_bvh fuzz_cache fuzz_config fuzz_phases; do
  rm -rf "$out/findings/$t" && mkdir -p "$out/findings/$t"
  echo "== $t ($seconds s)"
  set +e
  "$out/$t" "$out/corpus/$t" -max_total_time="$seconds" -timeout=1 -rss_limit_mb=2048 -malloc_limit_mb=1024 \
    -max_len=65536 -print_final_stats=1 -artifact_prefix="$out/findings/$t/" > "$out/$t.log" 2>&1
  rc=$?
  set -e
  runs=$(grep -o 'stat::number_of_executed_units: *[0-9]*' "$out/$t.log" | grep -o '[0-9]*$' || echo 0)
  found=$(find "$out/findings/$t" -type f | wc -l)
  echo "$t: $runs executions in $seconds s, $found findings (exit $rc)" | tee -a "$out/fuzz-summary.txt"
  [ "$rc" -eq 0 ] && [ "$found" -eq 0 ] || { status=1; tail -n 30 "$out/$t.log"; }
done
exit $status
