# DeepPhase (PAE) baseline end to end: train a tiny run on the synthetic set
# (30 fps, 30-frame windows), resume it, encode (per-frame phase manifold)
# and reconstruct a clip with it; bad input fails with one line.
cli_test(deepphase_train 0 "trained 20 steps" SETUP cli_deepphase_run REQUIRES cli_clean
  COMMAND train --model deepphase --config tiny --data synthetic --out ${OUT}/deepphase_run --fps 30 --window 30
          --stride 10 --steps 20 --batch-size 8 --val-every 10 --checkpoint-every 10)
cli_test(deepphase_resume 0 "trained 5 steps" SETUP cli_deepphase_resumed REQUIRES cli_deepphase_run
  COMMAND train --out ${OUT}/deepphase_run --resume --steps 25)
cli_test(deepphase_encode 0 "DeepPhase-8C: 90 frames at 30 fps, 8 channels, per-frame manifold"
  SETUP cli_deepphase_phases REQUIRES "cli_deepphase_resumed;cli_input"
  COMMAND encode ${OUT}/deepphase_run ${OUT}/jog.bvh --out ${OUT}/jog_deepphase.json)
cli_test(deepphase_reconstruct 0 "\\(90 frames at 30 fps\\)" REQUIRES "cli_deepphase_resumed;cli_input"
  COMMAND reconstruct ${OUT}/deepphase_run ${OUT}/jog.bvh --out ${OUT}/jog_deepphase.bvh)
cli_test(deepphase_reconstruct_60fps 0 "\\(179 frames at 60 fps\\)" REQUIRES "cli_deepphase_resumed;cli_input"
  COMMAND reconstruct ${OUT}/deepphase_run ${OUT}/jog.bvh --fps 60 --out ${OUT}/jog_deepphase_60fps.bvh)
cli_test(deepphase_reconstruct_joints 1 "a DeepPhase run reconstructs every joint" REQUIRES "cli_deepphase_resumed;cli_input"
  COMMAND reconstruct ${OUT}/deepphase_run ${OUT}/jog.bvh --joints LeftLeg --out ${OUT}/never.bvh)
cli_test(deepphase_run_as_funphase 1 "a DeepPhase run, not an autoencoder run" REQUIRES "cli_deepphase_phases"
  COMMAND decode ${OUT}/deepphase_run ${OUT}/jog_deepphase.json --out ${OUT}/never.bvh)
cli_test(deepphase_funphase_preset 1 "paper.json: [a-z_]+: unknown key \\(is this a DeepPhase preset\\?\\)"
  COMMAND train --model deepphase --config paper --data synthetic --out ${OUT}/never)
cli_test(funphase_deepphase_preset 1 "deepphase_small.json: a DeepPhase preset: train it with --model deepphase"
  COMMAND train --config deepphase_small --data synthetic --out ${OUT}/never)
cli_test(deepphase_dropout 1 "--dropout: DeepPhase's Periodic Autoencoder has no transformer blocks"
  COMMAND train --model deepphase --config tiny --data synthetic --out ${OUT}/never --dropout 0.1)
cli_test(deepphase_short_window 1 "at least 4 frames"
  COMMAND train --model deepphase --config tiny --data synthetic --out ${OUT}/never --window 3)
cli_test(deepphase_skeleton_mismatch 1 "matches none of the run's training skeletons" REQUIRES cli_deepphase_resumed
  COMMAND encode ${OUT}/deepphase_run ${FUNPHASE_SHARED_DATA}/mann_dog/bvh/D1_001_KAN01_001.bvh --out ${OUT}/never.json)
