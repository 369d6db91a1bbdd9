#!/usr/bin/env bash
# The main job on the embedded synthetic gaits: train the tiny FunPhase
# preset, then reconstruct a walk at twice its frame rate and encode its
# phases, and the model beside a PCA of the same code size. A few minutes
# on 2 cores. Outputs go to $FUNPHASE_DEMO_OUT
# (default: demo-out/), replaced on every run.
set -euo pipefail
build=${1:-build}
bin="$build/bin/funphase"
out=${FUNPHASE_DEMO_OUT:-demo-out}
rm -rf "$out"
mkdir -p "$out"

echo "== the synthetic data set"
"$bin" info synthetic | tail -n 8
echo
echo "== a synthetic walk at 30 fps (stride frequency known)"
"$bin" synth --style walk --seconds 4 --fps 30 --seed 11 --out "$out/walk_30fps.bvh"
echo
echo "== training the tiny FunPhase preset on the synthetic set"
"$bin" train --config tiny --data synthetic --out "$out/run" --fps 30 --window 30 \
  --steps 2400 --batch-size 16 --lr 3e-3 --warmup 50 --val-every 400 --checkpoint-every 400 \
  --input-times 1 --speed-augment 0.3
echo
echo "== the model beside the linear floor: a PCA with as many numbers per window (validation clips)"
"$bin" eval --data synthetic --runs "$out/run" --split val --no-inbetween --no-superres --out "$out/eval" 2>/dev/null |
  sed -n '/^| Method | Position/,/^| Ground truth/p'
echo
echo "== reconstruction at twice the frame rate (60 fps) and the phase parameters"
"$bin" reconstruct "$out/run" "$out/walk_30fps.bvh" --fps 60 --out "$out/walk_reconstructed_60fps.bvh"
"$bin" encode "$out/run" "$out/walk_30fps.bvh" --out "$out/walk_phases.json"
echo
echo "Done. Open these in Blender (File > Import > Motion Capture (.bvh)) or any BVH viewer:"
echo "  input:          $out/walk_30fps.bvh"
echo "  reconstruction: $out/walk_reconstructed_60fps.bvh"
echo "  phases:         $out/walk_phases.json"
echo "  run folder:     $out/run (config.json, log.jsonl, checkpoint.pt, checkpoint.safetensors, metrics)"
