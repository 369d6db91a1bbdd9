# Fault tests with real processes (issue 14): a training killed with SIGKILL
# at an arbitrary moment and resumed ends with the same weights as one never
# interrupted, for the autoencoder, the latent diffusion and the controller.
set(FP $<TARGET_FILE:funphase>)
set(WORK ${CMAKE_CURRENT_BINARY_DIR}/work)
set(KILL ${CMAKE_CURRENT_SOURCE_DIR}/kill_resume.sh)
add_executable(checkpoint_digest checkpoint_digest.cpp)
target_link_libraries(checkpoint_digest PRIVATE ${TORCH_LIBRARIES})
target_include_directories(checkpoint_digest PRIVATE ${PROJECT_SOURCE_DIR}/include)
funphase_target_settings(checkpoint_digest)
funphase_test_optimization(checkpoint_digest)
set(DIGEST $<TARGET_FILE:checkpoint_digest>)

add_test(NAME faults_kill_resume_train
  COMMAND bash ${KILL} ${FP} ${DIGEST} ${WORK}/train 30
          train --config tiny --data synthetic --fps 30 --window 30 --steps 80 --batch-size 8
          --val-every 40 --checkpoint-every 10 --seed 3)
set_tests_properties(faults_kill_resume_train PROPERTIES LABELS "faults;slow" TIMEOUT 600
  FIXTURES_SETUP faults_ae)

# The diffusion and controller runs stand on the autoencoder the test above trained.
add_test(NAME faults_kill_resume_diffusion
  COMMAND bash ${KILL} ${FP} ${DIGEST} ${WORK}/diffusion 30
          train-diffusion --ae ${WORK}/train/straight --data synthetic --config tiny --steps 80 --checkpoint-every 10)
add_test(NAME faults_kill_resume_controller
  COMMAND bash ${KILL} ${FP} ${DIGEST} ${WORK}/controller 30
          train-controller --ae ${WORK}/train/straight --data synthetic --config tiny --steps 80 --checkpoint-every 10)
set_tests_properties(faults_kill_resume_diffusion faults_kill_resume_controller PROPERTIES
  LABELS "faults;slow" TIMEOUT 600 FIXTURES_REQUIRED faults_ae)

# fault_test(NAME RC REGEX COMMAND args...): one funphase run, exit code and output checked.
set(CHECK ${PROJECT_SOURCE_DIR}/tests/apps/run_and_check.cmake)
function(fault_test name rc regex)
  cmake_parse_arguments(ARG "" "" "COMMAND" ${ARGN})
  string(REPLACE ";" "|" command "${FP};${ARG_COMMAND}")
  add_test(NAME faults_${name}
    COMMAND ${CMAKE_COMMAND} "-DCOMMAND=${command}" -DEXPECT_RC=${rc} "-DEXPECT_REGEX=${regex}" -P ${CHECK})
  set_tests_properties(faults_${name} PROPERTIES LABELS faults TIMEOUT 300)
endfunction()

# A NaN planted in a real file: refused with its file, line and channel.
set(DOG ${FUNPHASE_SHARED_DATA}/mann_dog/bvh/D1_010_KAN01_002.bvh)
if(EXISTS ${DOG})
  file(READ ${DOG} dog_text)
  string(REGEX REPLACE "(Frame Time:[^\n]*\n)[^ \t\n]+" "\\1nan" nan_text "${dog_text}")
  file(MAKE_DIRECTORY ${WORK})
  file(WRITE ${WORK}/nan_dog.bvh "${nan_text}")
  fault_test(nan_in_bvh 1 "nan_dog\\.bvh:[0-9]+: value 'nan' is not finite \\(frame 1, [A-Za-z]+ Xposition\\)"
    COMMAND info ${WORK}/nan_dog.bvh)
endif()

# A learning rate that overflows the weights: a clear error, not a run of NaNs.
add_test(NAME faults_prepare COMMAND ${CMAKE_COMMAND} -E rm -rf ${WORK}/lr_overflow)
set_tests_properties(faults_prepare PROPERTIES FIXTURES_SETUP faults_clean LABELS faults)
fault_test(lr_overflow 1 "training diverged at step [0-9]+"
  COMMAND --threads 1 train --config tiny --data synthetic --fps 30 --window 30 --steps 40 --batch-size 8
          --lr 1e30 --warmup 0 --checkpoint-every 5 --out ${WORK}/lr_overflow)
set_tests_properties(faults_lr_overflow PROPERTIES FIXTURES_REQUIRED faults_clean)

# A full disk at a checkpoint and a diverged run: each a clear error, the
# checkpoint before it intact bit for bit, the run resumable.
add_test(NAME faults_checkpoint_survives
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/checkpoint_survives.sh ${FP} ${DIGEST} ${WORK}/survives)
set_tests_properties(faults_checkpoint_survives PROPERTIES LABELS faults TIMEOUT 300)
