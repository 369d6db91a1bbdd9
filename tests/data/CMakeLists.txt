# data_test: every *_test.cpp here (synthetic_test.cpp included); the ones
# named *_slow_test.cpp (whole-folder loads) form data_slow_test, labelled slow.
file(GLOB FUNPHASE_DATA_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_test.cpp)
file(GLOB FUNPHASE_DATA_SLOW_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_slow_test.cpp)
if(FUNPHASE_DATA_SLOW_TESTS)
  list(REMOVE_ITEM FUNPHASE_DATA_TESTS ${FUNPHASE_DATA_SLOW_TESTS})
endif()
funphase_add_test(data_test
  SOURCES ${FUNPHASE_DATA_TESTS}
  DEPENDS funphase_data)
if(FUNPHASE_DATA_SLOW_TESTS)
  funphase_add_test(data_slow_test
    SOURCES ${FUNPHASE_DATA_SLOW_TESTS}
    DEPENDS funphase_data
    LABELS slow)
endif()
