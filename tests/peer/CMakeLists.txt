# The Python peer (bench/python_peer) against the C++ network: peer_fixture
# writes a model's weights, inputs and every C++ result to a safetensors file;
# check_peer.py rebuilds the network in PyTorch eager from it and must get the
# same encoding, decoding, loss and gradients. Where the Python has no torch
# (Debian: python3-torch) the check exits 77 and ctest counts it as skipped.
# FUNPHASE_PEER_PYTHON: tests/CMakeLists.txt.

add_executable(peer_fixture peer_fixture.cpp)
target_link_libraries(peer_fixture PRIVATE funphase_train)
funphase_target_settings(peer_fixture)
funphase_test_optimization(peer_fixture)

set(PEER_OUT ${CMAKE_CURRENT_BINARY_DIR}/peer_out)
file(MAKE_DIRECTORY ${PEER_OUT})
foreach(variant small small:function_ae small:at_query_time tiny)
  string(REPLACE ":" "_" id ${variant})
  string(REPLACE "small" "${PROJECT_SOURCE_DIR}/configs/small.json" preset ${variant})
  string(REPLACE "tiny" "${PROJECT_SOURCE_DIR}/configs/tiny.json" preset ${preset})
  add_test(NAME peer_fixture_${id} COMMAND peer_fixture ${preset} ${PEER_OUT}/${id}.safetensors)
  set_tests_properties(peer_fixture_${id} PROPERTIES LABELS peer TIMEOUT 120 FIXTURES_SETUP peer_${id})
  if(FUNPHASE_PEER_PYTHON)
    add_test(NAME python_peer_${id}
             COMMAND ${FUNPHASE_PEER_PYTHON} ${PROJECT_SOURCE_DIR}/bench/python_peer/check_peer.py
                     ${PEER_OUT}/${id}.safetensors)
    set_tests_properties(python_peer_${id} PROPERTIES LABELS peer TIMEOUT 120 SKIP_RETURN_CODE 77
                         FIXTURES_REQUIRED peer_${id})
  endif()
endforeach()

# A trained run (the CLI tests' tiny model on synthetic data): the peer reads
# the weights file training wrote and must compute what funphase computes.
set(CLI_RUN ${PROJECT_BINARY_DIR}/tests/cli/cli_out/run)
add_test(NAME peer_fixture_trained_run COMMAND peer_fixture run:${CLI_RUN} ${PEER_OUT}/trained_run.safetensors)
set_tests_properties(peer_fixture_trained_run PROPERTIES LABELS peer TIMEOUT 120 FIXTURES_REQUIRED cli_run
                     FIXTURES_SETUP peer_trained_run)
if(FUNPHASE_PEER_PYTHON)
  add_test(NAME python_peer_trained_run
           COMMAND ${FUNPHASE_PEER_PYTHON} ${PROJECT_SOURCE_DIR}/bench/python_peer/check_peer.py
                   ${PEER_OUT}/trained_run.safetensors)
  set_tests_properties(python_peer_trained_run PROPERTIES LABELS peer TIMEOUT 120 SKIP_RETURN_CODE 77
                       FIXTURES_REQUIRED peer_trained_run)
endif()
