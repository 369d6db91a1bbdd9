funphase_add_test(train_test
  SOURCES schedule_test.cpp losses_test.cpp checkpoint_test.cpp training_loop_test.cpp step_driver_test.cpp data_parallel_test.cpp mixed_skeleton_test.cpp query_targets_test.cpp trainer_test.cpp batch_prefetch_test.cpp clip_codec_test.cpp run_config_test.cpp run_folder_test.cpp same_statistics_test.cpp
  DEPENDS funphase_train)
funphase_add_test(deepphase_train_test
  SOURCES deepphase_run_test.cpp
  DEPENDS funphase_train)
if(FUNPHASE_KNOWN_ANSWER_TESTS)
  # The phase known answer trains a PAE for 500 steps (about 30 s on one core).
  funphase_add_test(deepphase_phase_test
    SOURCES deepphase_phase_test.cpp
    DEPENDS funphase_train
    LABELS slow known-answer
    COST 30)
  # FunPhase's own: a tiny equivariant model for 1,200 steps (about 150 s on one core).
  funphase_add_test(funphase_phase_test
    SOURCES funphase_phase_test.cpp
    DEPENDS funphase_train
    LABELS slow known-answer
    COST 150)
else()
  message(STATUS "funphase: the phase known-answer tests are not built (FUNPHASE_KNOWN_ANSWER_TESTS=OFF)")
endif()
