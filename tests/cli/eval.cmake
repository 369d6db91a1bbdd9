# funphase eval: Table 1 and Table 7 of a tiny run on the synthetic set's
# held-out clips; an unknown run folder is a one-line error.
cli_test(eval 0 "Position \\(cm\\) ↓ \\| Orientation \\(rad\\) ↓ \\| NPSS ↓ \\| Sliding ↓ \\| Penetration \\(cm\\) ↓ \\| ACL \\(m/s\\^2\\) ↓ \\|.*\\| FunPhase-8C \\| [0-9]+\\.[0-9]+ \\|.*\\| Ground truth \\| — \\| — \\| — \\| [0-9.]+ \\|.*\\| KF Dist\\. \\| 25 \\| 15 \\| 10 \\| 5 \\|.*\\| SLERP \\|.*\\| FunPhase-8C \\| [0-9.]+ \\|.*## Per clip.*\\| Clip \\| Frames \\| FunPhase-8C \\|.*\\| synthetic_[a-z]+_[0-9]+ \\| [0-9]+ \\| [0-9.]+ \\|.*wrote .*results\\.md and .*results\\.json"
  REQUIRES cli_run
  COMMAND eval --data synthetic --runs ${OUT}/run --split test --max-clips 2 --max-windows 16 --out ${OUT}/eval)
cli_test(eval_unknown_run 1 "no_such_run: not a run folder" REQUIRES cli_run
  COMMAND eval --data synthetic --runs ${OUT}/run ${OUT}/no_such_run --out ${OUT}/never)
cli_test(eval_bad_split 1 "--split: expected train, val, test or all, got 'holdout'" REQUIRES cli_run
  COMMAND eval --data synthetic --runs ${OUT}/run --split holdout --out ${OUT}/never)
cli_test(eval_with_deepphase 0 "\\| FunPhase-8C \\| [0-9.]+ \\|.*\\| DeepPhase-8C \\| [0-9.]+ \\| [0-9.]+ \\| [0-9.]+ \\|.*\\| Ground truth \\|"
  REQUIRES "cli_run;cli_deepphase_resumed"
  COMMAND eval --data synthetic --runs ${OUT}/run ${OUT}/deepphase_run --max-clips 1 --no-inbetween --out ${OUT}/eval_deepphase)
# The linear floor: PCA rows of the sizes --pca names (by default one per code
# size: the tiny FunPhase-8C's 4 x 8 = 32); --pca with --no-pca is refused.
cli_test(eval_pca 0 "\\| FunPhase-8C \\| [0-9.]+ \\|.*\\| PCA-32 \\| [0-9.]+ \\|.*\\| PCA-5 \\| [0-9.]+ \\|.*Numbers per window in each code: FunPhase-8C 32, PCA-32 32, PCA-5 5\\."
  REQUIRES cli_run
  COMMAND eval --data synthetic --runs ${OUT}/run --max-clips 1 --no-inbetween --pca 32,5 --out ${OUT}/eval_pca)
cli_test(eval_pca_and_no_pca 1 "--pca and --no-pca" REQUIRES cli_run
  COMMAND eval --data synthetic --runs ${OUT}/run --pca 8 --no-pca --out ${OUT}/never)
cli_test(eval_clips_shorter_than_window 0 "no clip has 1000 frames at the rate of .*run; no in-betweening table" REQUIRES cli_run
  COMMAND eval --data synthetic --runs ${OUT}/run --max-clips 1 --window 1000 --out ${OUT}/eval_long_window)
# --split-in-time: every clip cut into train / val / test frames; eval cuts
# the freshly loaded clips the same way (20 synthetic clips -> 60 parts, a
# third of them test), and refuses to compare it with a run split by clip.
cli_test(train_split_in_time 0 "trained 10 steps" SETUP cli_time_run REQUIRES cli_clean
  COMMAND train --config tiny --data synthetic --out ${OUT}/time_run --fps 30 --window 30 --steps 10
          --split-in-time --val-fraction 0.2 --test-fraction 0.3)
cli_test(eval_split_in_time 0 "2 of 60 clips are in the test split of every run" REQUIRES cli_time_run
  COMMAND eval --data synthetic --runs ${OUT}/time_run --max-clips 2 --max-windows 8 --out ${OUT}/eval_time)
cli_test(eval_split_in_time_mismatch 1 "split the clips differently" REQUIRES "cli_run;cli_time_run"
  COMMAND eval --data synthetic --runs ${OUT}/time_run ${OUT}/run --out ${OUT}/never)
cli_test(train_bad_test_fraction 1 "--test-fraction" REQUIRES cli_clean
  COMMAND train --config tiny --data synthetic --out ${OUT}/never --test-fraction 1.5)
# --split all: every clip of the folder, no run's split reproduced (new
# recordings); for a run split in time the clips stay whole (20, not 60
# parts). The PCA floor is still fitted on the run's own training windows.
cli_test(eval_split_all 0 "all 20 clips \\(no split reproduced\\), 2 of them spread evenly.*\\| FunPhase-8C \\| [0-9.]+ \\|.*\\| PCA-32 \\| [0-9.]+ \\|"
  REQUIRES cli_run
  COMMAND eval --data synthetic --runs ${OUT}/run --split all --max-clips 2 --no-inbetween --no-superres --out ${OUT}/eval_all)
cli_test(eval_split_all_in_time 0 "all 20 clips \\(no split reproduced\\), 1 of them spread evenly.*\\| FunPhase-8C \\| [0-9.]+ \\|.*\\| PCA-32 \\| [0-9.]+ \\|"
  REQUIRES cli_time_run
  COMMAND eval --data synthetic --runs ${OUT}/time_run --split all --max-clips 1 --no-inbetween --no-superres --out ${OUT}/eval_all_time)
# Table 1 at the runs' 30 fps (the 60 fps synthetic clips resampled to it);
# the super-resolution table decodes the clips at their own 60 fps: FunPhase
# queries its decoder there, DeepPhase and PCA are resampled from 30 fps.
cli_test(eval_superres 0 "resampled to the runs' 30 fps.*## Super-resolution.*\\| FunPhase-8C \\| decoded at 60 fps \\| [0-9.]+ \\| [0-9.]+ \\| [0-9.na/]+ \\| [0-9.]+ \\|.*\\| DeepPhase-8C \\| resampled from 30 fps \\| [0-9.]+ \\|.*\\| PCA-32 \\| resampled from 30 fps \\| [0-9.]+ \\|.*\\| Ground truth \\| 60 fps \\| — \\| — \\| — \\| [0-9.]+ \\|"
  REQUIRES "cli_run;cli_deepphase_resumed"
  COMMAND eval --data synthetic --runs ${OUT}/run ${OUT}/deepphase_run --max-clips 1 --no-inbetween --out ${OUT}/eval_superres)
# --no-superres: no such section (no heading between Table 1 and the per-clip table), one line saying so.
cli_test(eval_no_superres 0 "Numbers per window in each code: [^#]*Super-resolution table: not computed \\(--no-superres\\)\\.[^#]*## Per clip[^#]*wrote .*results\\.md"
  REQUIRES cli_run
  COMMAND eval --data synthetic --runs ${OUT}/run --max-clips 1 --no-inbetween --no-pca --no-superres --out ${OUT}/eval_no_superres)
