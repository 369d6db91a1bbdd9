# The neural motion controller on the synthetic set: trained for a few steps
# on the phase manifold of the tiny FunPhase run (cli_run), resumed, driven
# along a line; the no-phase ablation; bad input fails in one line.
cli_test(train_controller 0 "trained 30 controller steps \\([0-9]+ parameters, funphase phases\\)"
  SETUP cli_controller REQUIRES cli_run_resumed
  COMMAND train-controller --ae ${OUT}/run --data synthetic --out ${OUT}/controller --config tiny --steps 30
          --checkpoint-every 10)
cli_test(train_controller_resume 0 "trained 10 controller steps.*now ends at step 40 instead of 30"
  SETUP cli_controller_resumed REQUIRES cli_controller
  COMMAND train-controller --out ${OUT}/controller --resume --steps 40)
json_check(train_controller_resume_records_steps ${OUT}/controller/config.json "controller|train|steps" 40
  REQUIRES cli_controller_resumed)
if(FUNPHASE_PROCESS_GROUPS)  # two ranks (c10d Gloo), then driven by one process
  cli_test(train_controller_nproc 0 "trained 10 controller steps" SETUP cli_controller_dp REQUIRES cli_run_resumed
    COMMAND --nproc 2 train-controller --ae ${OUT}/run --data synthetic --out ${OUT}/controller_dp --config tiny
            --steps 10)
  cli_test(control_data_parallel_run 0 "line_dp\\.bvh" REQUIRES cli_controller_dp
    COMMAND control ${OUT}/controller_dp --path line --seconds 2 --out ${OUT}/line_dp.bvh)
endif()
cli_test(train_controller_no_phase 0 "trained 10 controller steps \\([0-9]+ parameters, none phases\\)" REQUIRES cli_run_resumed
  COMMAND train-controller --ae ${OUT}/run --data synthetic --phase none --out ${OUT}/controller_none --config tiny
          --steps 10)
cli_test(train_controller_refuses_to_overwrite 1 "already holds a trained controller" REQUIRES cli_controller
  COMMAND train-controller --ae ${OUT}/run --out ${OUT}/controller)
cli_test(train_controller_bad_phase 1 "unknown phase source 'contact'" REQUIRES cli_run_resumed
  COMMAND train-controller --ae ${OUT}/run --phase contact --out ${OUT}/never_controller)
cli_test(control_line 0 "trajectory error: mean root distance to the path [0-9.]+ cm" REQUIRES cli_controller_resumed
  COMMAND control ${OUT}/controller --path line --speed 130 --seconds 3 --style walk --out ${OUT}/control_line.bvh)
# Refused before the run is read: the folder does not exist.
cli_test(control_bad_bias 1 "--bias-position must be a finite number > 0 \\(got 0\\)"
  COMMAND control ${OUT}/no_controller --path line --bias-position 0 --out ${OUT}/never.bvh)
cli_test(control_bad_bias_direction 1 "--bias-direction must be a finite number > 0 \\(got nan\\)"
  COMMAND control ${OUT}/no_controller --path line --bias-direction nan --out ${OUT}/never.bvh)
cli_test(control_negative_bias 1 "--bias-position must be a finite number > 0 \\(got -1e-09\\)"
  COMMAND control ${OUT}/no_controller --path line --bias-position -1e-9 --out ${OUT}/never.bvh)
cli_test(control_unknown_path 1 "unknown path 'spiral'" REQUIRES cli_controller
  COMMAND control ${OUT}/controller --path spiral --out ${OUT}/never.bvh)
cli_test(control_unknown_style 1 "unknown style 'moonwalk'" REQUIRES cli_controller
  COMMAND control ${OUT}/controller --path circle --style moonwalk --out ${OUT}/never.bvh)
cli_test(control_not_a_controller 1 "not a controller run" REQUIRES cli_run_resumed
  COMMAND control ${OUT}/run --path line --out ${OUT}/never.bvh)
