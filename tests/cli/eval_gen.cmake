# Style classifier and generation metrics (docs/generation-metrics.md) on the
# synthetic set: a classifier trained for a few epochs (fixture
# cli_classifier), eval-gen on the tiny diffusion run of diffusion.cmake.
cli_test(train_classifier 0 "held-out accuracy [0-9.]+ % of [0-9]+ windows" SETUP cli_classifier REQUIRES cli_clean
  COMMAND train-classifier --data synthetic --out ${OUT}/classifier --epochs 3 --batch-size 64 --threads 1)
cli_test(train_classifier_refuses_to_overwrite 1 "already holds a trained classifier" REQUIRES cli_classifier
  COMMAND train-classifier --data synthetic --out ${OUT}/classifier)
cli_test(train_classifier_unknown_label 1 "no clip carries a 'mood' label" REQUIRES cli_clean
  COMMAND train-classifier --data synthetic --label mood --out ${OUT}/never_classifier)
cli_test(train_classifier_short_clips 1 "no training window" REQUIRES cli_clean
  COMMAND train-classifier --data synthetic --window 1000 --out ${OUT}/never_classifier)
cli_test(eval_gen 0 "\\| Real motion \\| - \\| [0-9.]+ ± [0-9.]+ \\|" REQUIRES "cli_classifier;cli_diff"
  COMMAND eval-gen --data synthetic --classifier ${OUT}/classifier --diffusion ${OUT}/diff --count 2 --repeats 2
          --steps 2,3 --threads 1 --out ${OUT}/eval_gen)
cli_test(eval_gen_missing_classifier 1 "no_classifier: not a style classifier folder" REQUIRES cli_diff
  COMMAND eval-gen --data synthetic --classifier ${OUT}/no_classifier --diffusion ${OUT}/diff --out ${OUT}/never)
cli_test(eval_gen_count_too_small 1 "--count must be at least 2" REQUIRES "cli_classifier;cli_diff"
  COMMAND eval-gen --data synthetic --classifier ${OUT}/classifier --diffusion ${OUT}/diff --count 1 --out ${OUT}/never)
# Table 6: a second tiny diffusion run that differs only in the phase
# transform: 25 steps, as many as the diff run once resumed (its config.json
# records the extended total, so a 20-step run would differ in steps too).
cli_test(train_diffusion_no_phase_transform 0 "diffusion run folder" SETUP cli_diff_nopt REQUIRES cli_run_resumed
  COMMAND train-diffusion --ae ${OUT}/run --data synthetic --out ${OUT}/diff_nopt --config tiny --steps 25
          --checkpoint-every 10 --no-phase-transform)
# The global --threads holds (eval-gen's own --threads 0 once reset it to one per core).
cli_test(eval_gen_phase_ablation 0 "1 threads\\..*\\| No \\| `[^`]*diff_nopt` \\|" REQUIRES "cli_classifier;cli_diff_resumed;cli_diff_nopt"
  COMMAND --threads 1 eval-gen --data synthetic --classifier ${OUT}/classifier --diffusion ${OUT}/diff ${OUT}/diff_nopt
          --count 2 --repeats 1 --steps 2 --out ${OUT}/eval_gen_ablation)
