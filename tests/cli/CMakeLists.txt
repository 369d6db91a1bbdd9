# End-to-end runs of the autoencoder subcommands on the synthetic set: a tiny
# model is trained once (fixture), then every command runs on it; bad input
# must fail with exit code 1 and a one-line reason naming the problem.
set(FP $<TARGET_FILE:funphase>)
set(CHECK ${PROJECT_SOURCE_DIR}/tests/apps/run_and_check.cmake)
set(OUT ${CMAKE_CURRENT_BINARY_DIR}/cli_out)

# cli_test(NAME RC REGEX [SETUP fixture] [REQUIRES fixtures...] [REJECT regex]
#          [LAUNCHER program args...] COMMAND args...): LAUNCHER runs funphase
# (taskset -c 0); REJECT is output that must not appear.
function(cli_test name rc regex)
  cmake_parse_arguments(ARG "" "SETUP;REJECT" "REQUIRES;LAUNCHER;COMMAND" ${ARGN})
  set(command ${ARG_LAUNCHER} ${FP} ${ARG_COMMAND})
  string(REPLACE ";" "|" command "${command}")
  set(extra "")
  if(NOT rc EQUAL 0)
    set(extra -DEXPECT_LINES=1)
  endif()
  if(DEFINED ARG_REJECT)
    list(APPEND extra "-DREJECT_REGEX=${ARG_REJECT}")
  endif()
  add_test(NAME cli_${name}
    COMMAND ${CMAKE_COMMAND} "-DCOMMAND=${command}" -DEXPECT_RC=${rc} "-DEXPECT_REGEX=${regex}" ${extra} -P ${CHECK})
  set_tests_properties(cli_${name} PROPERTIES LABELS cli TIMEOUT 600)
  if(ARG_SETUP)
    set_tests_properties(cli_${name} PROPERTIES FIXTURES_SETUP ${ARG_SETUP})
  endif()
  if(ARG_REQUIRES)
    set_tests_properties(cli_${name} PROPERTIES FIXTURES_REQUIRED "${ARG_REQUIRES}")
  endif()
endfunction()

# json_check(NAME FILE KEYS EXPECT REQUIRES fixtures...): one value of a JSON
# file written by an earlier test (KEYS "a|b|c", tests/apps/json_value_check.cmake).
function(json_check name file keys expect)
  cmake_parse_arguments(ARG "" "" "REQUIRES" ${ARGN})
  add_test(NAME cli_${name} COMMAND ${CMAKE_COMMAND} "-DFILE=${file}" "-DKEYS=${keys}" "-DEXPECT=${expect}"
    -P ${PROJECT_SOURCE_DIR}/tests/apps/json_value_check.cmake)
  set_tests_properties(cli_${name} PROPERTIES LABELS cli FIXTURES_REQUIRED "${ARG_REQUIRES}")
endfunction()

add_test(NAME cli_prepare COMMAND ${CMAKE_COMMAND} -E rm -rf ${OUT})
set_tests_properties(cli_prepare PROPERTIES FIXTURES_SETUP cli_clean LABELS cli)

cli_test(synth 0 "stride frequency" SETUP cli_input REQUIRES cli_clean
  COMMAND synth --style jog --seconds 3 --fps 30 --out ${OUT}/jog.bvh)
cli_test(synth_unknown_style 1 "unknown style 'moonwalk'" COMMAND synth --style moonwalk --out ${OUT}/never.bvh)
cli_test(train 0 "trained 20 steps" SETUP cli_run REQUIRES cli_clean
  COMMAND train --config tiny --data synthetic --out ${OUT}/run --fps 30 --window 30 --stride 10
          --steps 20 --batch-size 8 --val-every 10 --checkpoint-every 10)
cli_test(train_refuses_to_overwrite 1 "already holds a trained autoencoder run" SETUP cli_refused REQUIRES cli_run
  COMMAND train --config tiny --data synthetic --out ${OUT}/run)
cli_test(train_unknown_preset 1 "huge" COMMAND train --config huge --data synthetic --out ${OUT}/never)
# The small_frames preset (frame reader with frame_interpolation) trains from
# the CLI and its run encodes a clip from keyframes only (in-betweening input).
cli_test(train_small_frames 0 "trained 3 steps" SETUP cli_run_frames REQUIRES cli_clean
  COMMAND train --config small_frames --data synthetic --out ${OUT}/run_frames --fps 30 --window 30 --stride 10
          --steps 3 --batch-size 4 --val-every 3 --checkpoint-every 3)
# --dropout reaches the trainer (small_frames: the frame reader has no
# transformer block, so only the joint decoder's 2 and the root decoder's 1),
# and a resumed run keeps its own.
cli_test(train_dropout 0 "residual dropout 0.1 in 3 transformer blocks" SETUP cli_run_dropout REQUIRES cli_clean
  COMMAND train --config small_frames --data synthetic --out ${OUT}/run_dropout --fps 30 --window 30 --stride 10
          --steps 2 --batch-size 4 --val-every 2 --checkpoint-every 2 --dropout 0.1)
cli_test(train_dropout_resume 1 "a resumed run keeps the dropout it was started with \\(0.1\\)" REQUIRES cli_run_dropout
  COMMAND train --out ${OUT}/run_dropout --resume --steps 3 --dropout 0.2)
# --prefetch on: the batches are built on a second thread (the same batches:
# tests/train's PrefetchedBatches and DeepPhaseRun tests check the weights).
cli_test(train_prefetch_deepphase 0 "trained 3 steps.*every step's batch after the first is built on a second thread" REQUIRES cli_clean
  COMMAND train --model deepphase --config deepphase_tiny --data synthetic --out ${OUT}/run_prefetch --fps 30
          --window 30 --stride 10 --steps 3 --batch-size 4 --val-every 3 --checkpoint-every 3 --prefetch on)
# The progress line before the run's first validation: "val -", not "val nan".
cli_test(train_progress_before_validation 0 "train step 1/3 loss [0-9.]+ val - lr"
  REQUIRES cli_clean REJECT "val nan"
  COMMAND --threads 1 train --config tiny --data synthetic --out ${OUT}/run_progress_val
          --fps 30 --window 30 --stride 10 --steps 3 --batch-size 4 --val-every 3 --checkpoint-every 3)
# --prefetch auto (the default) from the CPUs this process may use: pinned to
# one, every step builds its batch itself, and says why (train::prefetch_pays
# has the rule's known answers in train_test).
find_program(TASKSET taskset)
if(TASKSET)
  cli_test(train_prefetch_auto_one_cpu 0 "trained 3 steps.*builds its batch itself \\(--prefetch auto: 1 usable CPU"
    REQUIRES cli_clean REJECT "built on a second thread" LAUNCHER ${TASKSET} -c 0
    COMMAND --threads 1 train --model deepphase --config deepphase_tiny --data synthetic --out ${OUT}/run_auto_one
            --fps 30 --window 30 --stride 10 --steps 3 --batch-size 4 --val-every 3 --checkpoint-every 3)
endif()
cli_test(train_prefetch_unknown 1 "--prefetch: maybe not in \\{auto,on,off\\}" REQUIRES cli_clean
  COMMAND train --data synthetic --out ${OUT}/never --prefetch maybe)
cli_test(inbetween_small_frames 0 "wrote [^ ]*jog_frames_inbetween.bvh \\(90 frames at 30 fps\\)" REQUIRES "cli_run_frames;cli_input"
  COMMAND inbetween ${OUT}/run_frames ${OUT}/jog.bvh --keyframe-every 10 --out ${OUT}/jog_frames_inbetween.bvh)
# The diffusion and controller runs are built on the run as resumed here: they
# record its checkpoint's fingerprint and refuse it once it changes.
# stdout (the result) comes before stderr (the notice) in what cli_test matches.
cli_test(train_resume 0 "trained 5 steps.*--steps 25 on resume: the run now ends at step 25 instead of 20"
  SETUP cli_run_resumed REQUIRES "cli_run;cli_refused"
  COMMAND train --out ${OUT}/run --resume --steps 25)
json_check(train_resume_records_steps ${OUT}/run/config.json "train|steps" 25 REQUIRES cli_run_resumed)
# --steps below the checkpoint's step is refused (the notice line comes
# first, so this checks the message, not a one-line stderr).
add_test(NAME cli_train_resume_before_the_checkpoint
  COMMAND ${CMAKE_COMMAND} "-DCOMMAND=${FP}|train|--out|${OUT}/run|--resume|--steps|10" -DEXPECT_RC=1
          "-DEXPECT_REGEX=checkpoint.pt is at step 25, past the 10 steps asked for" -P ${CHECK})
set_tests_properties(cli_train_resume_before_the_checkpoint PROPERTIES LABELS cli FIXTURES_REQUIRED cli_run_resumed)
# Data-parallel training on this machine: two ranks over c10d Gloo
# (runtime/process_group.h), resumed, then read by a single process; a
# command that does not train refuses --nproc.
# (Only where this build has process groups: runtime/CMakeLists.txt.)
if(FUNPHASE_PROCESS_GROUPS)
  cli_test(train_nproc 0 "trained 20 steps.*2 processes, data-parallel" SETUP cli_run_dp REQUIRES cli_clean
    COMMAND --nproc 2 train --config tiny --data synthetic --out ${OUT}/run_dp --fps 30 --window 30 --stride 10
            --steps 20 --batch-size 4 --val-every 10 --checkpoint-every 10)
  cli_test(train_nproc_resume 0 "trained 10 steps" SETUP cli_run_dp_resumed REQUIRES cli_run_dp
    COMMAND --nproc 2 train --out ${OUT}/run_dp --resume --steps 30)
  cli_test(encode_data_parallel_run 0 "windows of 30 frames" REQUIRES "cli_run_dp_resumed;cli_input"
    COMMAND encode ${OUT}/run_dp ${OUT}/jog.bvh --out ${OUT}/jog_dp_phases.json)
  cli_test(train_nproc_deepphase 0 "trained 10 steps" REQUIRES cli_clean
    COMMAND --nproc 2 train --model deepphase --config deepphase_tiny --data synthetic --out ${OUT}/run_dp_pae
            --fps 30 --window 30 --stride 10 --steps 10 --batch-size 4)
  # The ranks fail (no such data): each says so under its rank, the launcher
  # exits 1 and nothing waits.
  add_test(NAME cli_train_nproc_fails_together
    COMMAND ${CMAKE_COMMAND} "-DCOMMAND=${FP}|--nproc|2|train|--config|tiny|--data|${OUT}/no_such_folder|--out|${OUT}/never_dp"
            -DEXPECT_RC=1 "-DEXPECT_REGEX=rank 1: [^\n]*no_such_folder" -P ${CHECK})
  set_tests_properties(cli_train_nproc_fails_together PROPERTIES LABELS cli TIMEOUT 120 FIXTURES_REQUIRED cli_clean)
  # SIGTERM to the launcher reaches every rank; SIGKILL to it ends them too.
  add_test(NAME cli_train_nproc_signals COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/nproc_signal.sh ${FP} ${OUT}/nproc_signals)
  set_tests_properties(cli_train_nproc_signals PROPERTIES LABELS cli TIMEOUT 300 FIXTURES_REQUIRED cli_clean
    PASS_REGULAR_EXPRESSION "SIGKILL: launcher exited 137, no rank left")
  # A rank that fails after joining makes the others fail at their next
  # collective, not at the timeout (rank_failure.sh; skipped without python3,
  # which finds it a free port).
  add_test(NAME cli_train_rank_failure COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/rank_failure.sh ${FP} ${OUT}/rank_failure)
  set_tests_properties(cli_train_rank_failure PROPERTIES LABELS cli TIMEOUT 300 FIXTURES_REQUIRED cli_clean
    SKIP_RETURN_CODE 77 PASS_REGULAR_EXPRESSION "rank failure reaches the group" FAIL_REGULAR_EXPRESSION "FAILED:")
  # Under torchrun's agent (it serves the store; tests/cli/torchrun_agent.py
  # plays it with the Python peer's torch, skipped without one).
  add_test(NAME cli_train_under_torchrun_agent
    COMMAND ${FUNPHASE_PEER_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/torchrun_agent.py 2 ${FP} --threads 1 train
            --config tiny --data synthetic --out ${OUT}/run_torchrun --fps 30 --window 30 --stride 10 --steps 10
            --batch-size 4)
  set_tests_properties(cli_train_under_torchrun_agent PROPERTIES LABELS cli TIMEOUT 300 SKIP_RETURN_CODE 77
    FIXTURES_REQUIRED cli_clean PASS_REGULAR_EXPRESSION "exit codes \\[0, 0\\]")
else()
  cli_test(train_nproc_without_gloo 1 "built without c10d's Gloo backend" REQUIRES cli_clean
    COMMAND --nproc 2 train --config tiny --data synthetic --out ${OUT}/never_dp)
endif()
cli_test(nproc_refused 1 "funphase encode does not train data-parallel" REQUIRES cli_input
  COMMAND --nproc 2 encode ${OUT}/run ${OUT}/jog.bvh --out ${OUT}/never.json)
cli_test(encode 0 "windows of 30 frames, 8 channels, per-frame manifold" SETUP cli_phases REQUIRES "cli_run;cli_input"
  COMMAND encode ${OUT}/run ${OUT}/jog.bvh --out ${OUT}/jog_phases.json)
cli_test(reconstruct 0 "\\(179 frames at 60 fps\\)" REQUIRES "cli_run;cli_input"
  COMMAND reconstruct ${OUT}/run ${OUT}/jog.bvh --fps 60 --out ${OUT}/jog_60fps.bvh)
cli_test(reconstruct_joints 0 "\\(90 frames at 30 fps\\)" REQUIRES "cli_run;cli_input"
  COMMAND reconstruct ${OUT}/run ${OUT}/jog.bvh --joints LeftUpLeg,LeftLeg,LeftFoot --out ${OUT}/jog_left_leg.bvh)
cli_test(reconstruct_unknown_joint 1 "no joint 'Tail'" REQUIRES "cli_run;cli_input"
  COMMAND reconstruct ${OUT}/run ${OUT}/jog.bvh --joints Tail --out ${OUT}/never.bvh)
cli_test(decode 0 "\\(357 frames at 120 fps\\)" REQUIRES "cli_run;cli_phases"
  COMMAND decode ${OUT}/run ${OUT}/jog_phases.json --fps 120 --out ${OUT}/jog_decoded_120fps.bvh)
cli_test(decode_bad_json 1 "jog.bvh: malformed JSON" REQUIRES "cli_run;cli_input"
  COMMAND decode ${OUT}/run ${OUT}/jog.bvh --out ${OUT}/never.bvh)
cli_test(inbetween 0 "\\(90 frames at 30 fps\\)" REQUIRES "cli_run;cli_input"
  COMMAND inbetween ${OUT}/run ${OUT}/jog.bvh --keyframe-every 5 --out ${OUT}/jog_inbetween.bvh)
cli_test(missing_run 1 "no_such_run: not a run folder" REQUIRES cli_input
  COMMAND encode ${OUT}/no_such_run ${OUT}/jog.bvh --out ${OUT}/x.json)
cli_test(skeleton_mismatch 1 "matches none of the run's training skeletons.*needs a run trained with --joint-code heat" REQUIRES cli_run
  COMMAND reconstruct ${OUT}/run ${FUNPHASE_SHARED_DATA}/mann_dog/bvh/D1_001_KAN01_001.bvh --out ${OUT}/never.bvh)
cli_test(inbetween_free 0 "\\(90 frames at 30 fps\\)" REQUIRES "cli_run;cli_input"
  COMMAND inbetween ${OUT}/run ${OUT}/jog.bvh --keyframe-every 5 --free --out ${OUT}/jog_inbetween_free.bvh)
cli_test(eval_inbetween 0 "\\| SLERP \\| 0\\.00 \\|" REQUIRES cli_run
  COMMAND eval-inbetween ${OUT}/run --data synthetic --split train --distances 1,10 --window 25 --max-windows 8
          --out ${OUT}/inbetween.json)
cli_test(eval_inbetween_bad_split 1 "expected train, val or test" REQUIRES cli_run
  COMMAND eval-inbetween ${OUT}/run --data synthetic --split holdout)

# Further command tests live one feature a file (tests/cli/<feature>.cmake),
# using cli_test() and the fixtures above (cli_run: a tiny trained run at
# ${OUT}/run; cli_input: ${OUT}/jog.bvh).
foreach(part command_line control deepphase diffusion eval eval_gen multi_skeleton viz)
  include(${CMAKE_CURRENT_SOURCE_DIR}/${part}.cmake)
endforeach()
