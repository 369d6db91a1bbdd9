#!/usr/bin/env bash
# Table 3 on the small zoo (docs/multi-skeleton.md): one autoencoder over all
# five skeletons, diffusion conditioned on the skeleton, 32 generated motions
# of 2 s per body, AnyTop's metrics against one half of each body's folder,
# and the same protocol with real motion from the other half in place of the
# generated ("real motion" row). About 1 h 45 min on one thread.
#   scripts/experiments/zoo_table3.sh FUNPHASE WORK [SHARED_DATA]
# FUNPHASE: the binary; WORK: where chicken/, halves/, real_pieces/, runs/,
# gen/ and eval/ go (created); SHARED_DATA: ../shared/data by default.
# THREADS (default 1) is passed to every command (the doc's table used 1 for
# the autoencoder and 2 for diffusion, generation and eval-zoo).
set -euo pipefail
fp=$(realpath "$1")
mkdir -p "$2"
work=$(realpath "$2")  # absolute: the chicken's folder is named from inside it
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
data=$(realpath "${3:-$here/../shared/data}")
threads=${THREADS:-1}
bodies=(mann_dog bandai_namco 100style_sample chicken)
cd "$work"

# chicken/: the Truebones chicken's three motion clips (its 3-frame T-pose gives no window).
mkdir -p chicken
for clip in EggLaying IdlePecking Walk; do ln -sfn "$data/truebones_chicken/Chicken_$clip.bvh" chicken/; done

folder_of() { [ "$1" = chicken ] && echo "$work/chicken" || echo "$data/$1"; }

# halves/NAME_A, NAME_B: every other BVH file of the body's folder, sorted by path.
rm -rf halves
for name in "${bodies[@]}"; do
  mkdir -p "halves/${name}_A" "halves/${name}_B"
  i=0
  while IFS= read -r file; do
    half=$([ $((i % 2)) -eq 0 ] && echo A || echo B)
    ln -sfn "$file" "halves/${name}_$half/$(basename "$file")"
    i=$((i + 1))
  done < <(find -L "$(folder_of "$name")" -name '*.bvh' | LC_ALL=C sort)
  # find's failure inside <( ) escapes set -e: an empty half stops here, not after the training.
  for half in A B; do
    [ -n "$(ls -A "halves/${name}_$half")" ] || { echo "zoo_table3: halves/${name}_$half is empty" >&2; exit 1; }
  done
done

# real_pieces/NAME: up to 32 non-overlapping 2-s pieces of NAME_A, resampled to
# 30 fps: the first piece of every file in turn, then the second, and so on
# (files too short for another piece are passed over).
rm -rf real_pieces
for name in "${bodies[@]}"; do
  mkdir -p "real_pieces/$name"
  mapfile -t files < <(find -L "halves/${name}_A" -name '*.bvh' | LC_ALL=C sort)
  declare -A frames=() rate=()
  for file in "${files[@]}"; do
    info=$("$fp" info "$file")
    rate[$file]=$(awk '/^fps:/ { print $2 }' <<<"$info")
    frames[$file]=$(awk '/^frames:/ { print $2 }' <<<"$info")
  done
  count=0
  for piece in $(seq 0 1000); do
    added=0
    for file in "${files[@]}"; do
      [ "$count" -lt 32 ] || break 2
      span=$(awk -v r="${rate[$file]}" 'BEGIN { printf "%d", r * 2 + 0.5 }')
      start=$((piece * span))
      [ $((start + span)) -le "${frames[$file]}" ] || continue
      "$fp" convert "$file" "real_pieces/$name/$(basename "$file" .bvh)_$piece.bvh" --fps 30 \
        --start-frame "$start" --end-frame $((start + span)) >/dev/null
      count=$((count + 1))
      added=1
    done
    [ "$added" -eq 1 ] || break
  done
  unset frames rate
  echo "zoo_table3: real_pieces/$name: $count pieces"
done

"$fp" --threads "$threads" train --config small --joint-code heat --data "$data/mann_dog" --data "$data/bandai_namco" \
  --data "$data/100style_sample" --data chicken --data synthetic --fps 30 --steps 6000 --seed 0 --out runs/zoo5
"$fp" --threads "$threads" train-diffusion --ae runs/zoo5 --condition skeleton --config small --steps 2000 \
  --out runs/zoo5-diff
for name in "${bodies[@]}" synthetic; do  # synthetic: generated, not in the table's mean
  "$fp" --threads "$threads" generate runs/zoo5-diff --skeleton "$name" --count 32 --seconds 2 --steps 100 \
    --out "gen/$name"
done

# One eval-zoo call per row: the generated motion, then real pieces, against the B halves.
table() {  # $1: label, $2: folder holding one sub-folder per body, $3: output
  local args=()
  for name in "${bodies[@]}"; do args+=(--generated "$2/$name" --real "halves/${name}_B" --name "$name"); done
  "$fp" --threads "$threads" eval-zoo --fps 30 --real-stride 3 --label "$1" "${args[@]}" --out "$3"
}
table FunPhase gen eval/zoo
table "real motion" real_pieces eval/zoo_real
echo "zoo_table3: done; eval/zoo/results.md, eval/zoo_real/results.md"
