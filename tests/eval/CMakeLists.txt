# eval_test: every *_test.cpp here; the ones named *_slow_test.cpp form
# eval_slow_test, labelled slow.
file(GLOB FUNPHASE_EVAL_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_test.cpp)
file(GLOB FUNPHASE_EVAL_SLOW_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_slow_test.cpp)
if(FUNPHASE_EVAL_SLOW_TESTS)
  list(REMOVE_ITEM FUNPHASE_EVAL_TESTS ${FUNPHASE_EVAL_SLOW_TESTS})
endif()
if(FUNPHASE_EVAL_TESTS AND TARGET funphase_eval)
  funphase_add_test(eval_test SOURCES ${FUNPHASE_EVAL_TESTS} DEPENDS funphase_eval)
endif()
if(FUNPHASE_EVAL_SLOW_TESTS AND TARGET funphase_eval)
  funphase_add_test(eval_slow_test SOURCES ${FUNPHASE_EVAL_SLOW_TESTS} DEPENDS funphase_eval LABELS slow)
endif()
