# The diffusion commands on the tiny autoencoder run of the cli_run fixture
# (synthetic gaits at 30 fps, window 30; styles jog, march, shuffle, sneak, walk).
cli_test(train_diffusion 0 "trained 20 diffusion steps" SETUP cli_diff REQUIRES cli_run_resumed
  COMMAND train-diffusion --ae ${OUT}/run --data synthetic --out ${OUT}/diff --config tiny --steps 20
          --checkpoint-every 10)
cli_test(train_diffusion_refuses_to_overwrite 1 "already holds a trained diffusion run" SETUP cli_diff_refused
  REQUIRES cli_diff
  COMMAND train-diffusion --ae ${OUT}/run --out ${OUT}/diff --config tiny)
cli_test(train_diffusion_resume 0 "trained 5 diffusion steps.*now ends at step 25 instead of 20" SETUP cli_diff_resumed
  REQUIRES "cli_diff;cli_diff_refused"
  COMMAND train-diffusion --out ${OUT}/diff --resume --steps 25)
json_check(train_diffusion_resume_records_steps ${OUT}/diff/config.json "diffusion|train|steps" 25
  REQUIRES cli_diff_resumed)
cli_test(train_diffusion_resume_with_new_settings 1 "--condition is fixed when the run was created" REQUIRES cli_diff
  COMMAND train-diffusion --out ${OUT}/diff --resume --condition skeleton)
cli_test(train_diffusion_unknown_preset 1 "diffusion preset 'huge' not found" REQUIRES cli_run_resumed
  COMMAND train-diffusion --ae ${OUT}/run --out ${OUT}/never_diff --config huge)
cli_test(train_diffusion_on_a_missing_run 1 "no_such_run: not a run folder"
  COMMAND train-diffusion --ae ${OUT}/no_such_run --out ${OUT}/never_diff --config tiny)
# Two ranks (c10d Gloo), then sampled by one process.
if(FUNPHASE_PROCESS_GROUPS)
  cli_test(train_diffusion_nproc 0 "trained 10 diffusion steps" SETUP cli_diff_dp REQUIRES cli_run_resumed
    COMMAND --nproc 2 train-diffusion --ae ${OUT}/run --data synthetic --out ${OUT}/diff_dp --config tiny --steps 10)
  cli_test(generate_from_data_parallel_run 0 "walk_0\\.bvh \\(60 frames at 30 fps\\)" REQUIRES cli_diff_dp
    COMMAND generate ${OUT}/diff_dp --style walk --count 1 --seconds 2 --steps 5 --out ${OUT}/generated_dp)
endif()
cli_test(generate 0 "wrote [^\n]*jog_1\\.bvh \\(119 frames at 60 fps\\)" REQUIRES cli_diff_resumed
  COMMAND generate ${OUT}/diff --style jog --count 2 --seconds 2 --fps 60 --steps 10 --eta 0.5 --guidance 1.5
          --out ${OUT}/generated)
cli_test(generate_keyframes 0 "\\(90 frames at 30 fps\\)" REQUIRES "cli_diff_resumed;cli_input"
  COMMAND generate ${OUT}/diff --style walk --keyframes ${OUT}/jog.bvh --every 5 --steps 10 --out ${OUT}/from_keys)
cli_test(generate_complete 0 "\\(90 frames at 30 fps\\)" REQUIRES "cli_diff_resumed;cli_input"
  COMMAND generate ${OUT}/diff --style march --complete ${OUT}/jog.bvh --joints LeftUpLeg,LeftLeg,LeftFoot
          --steps 10 --out ${OUT}/completed)
cli_test(generate_unknown_style 1 "unknown style 'moonwalk' \\(known: jog, march, shuffle, sneak, walk\\)"
  REQUIRES cli_diff_resumed
  COMMAND generate ${OUT}/diff --style moonwalk --out ${OUT}/never_gen)
cli_test(generate_skeleton_mismatch 1 "matches none of the run's training skeletons" REQUIRES cli_diff_resumed
  COMMAND generate ${OUT}/diff --style jog --keyframes ${FUNPHASE_SHARED_DATA}/mann_dog/bvh/D1_001_KAN01_001.bvh
          --out ${OUT}/never_gen)
cli_test(generate_from_an_autoencoder_run 1 "not a diffusion run" REQUIRES cli_run_resumed
  COMMAND generate ${OUT}/run --style jog --out ${OUT}/never_gen)
cli_test(generate_missing_run 1 "no_such_diffusion: not a run folder"
  COMMAND generate ${OUT}/no_such_diffusion --style jog --out ${OUT}/never_gen)
cli_test(generate_bad_steps 1 "DDIM steps must be in 1..1000, got 2000" REQUIRES cli_diff_resumed
  COMMAND generate ${OUT}/diff --style jog --steps 2000 --out ${OUT}/never_gen)
