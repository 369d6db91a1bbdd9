# control_test: every *_test.cpp here (network, features, paths, training and
# generation on the synthetic gait).
file(GLOB FUNPHASE_CONTROL_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_test.cpp)
if(FUNPHASE_CONTROL_TESTS AND TARGET funphase_control)
  funphase_add_test(control_test SOURCES ${FUNPHASE_CONTROL_TESTS} DEPENDS funphase_control)
endif()
