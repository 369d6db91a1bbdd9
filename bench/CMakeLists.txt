# Google Benchmark targets: one executable per bench_*.cpp, run by `make bench`.
# They are left out of the default build (`cmake --build`, so `make test` and
# `make demo` never wait for them); the target funphase_bench builds them all,
# in the same build folder (scripts/bench.sh does that before running them).
file(GLOB FUNPHASE_BENCH_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/bench_*.cpp)
set(FUNPHASE_BENCH_LIBS funphase_core)
foreach(lib funphase_io funphase_runtime funphase_motion funphase_data funphase_nn funphase_train funphase_diffusion funphase_eval funphase_viz funphase_control)
  if(TARGET ${lib})
    list(APPEND FUNPHASE_BENCH_LIBS ${lib})
  endif()
endforeach()
add_custom_target(funphase_bench)
foreach(src ${FUNPHASE_BENCH_SOURCES})
  get_filename_component(name ${src} NAME_WE)
  add_executable(${name} EXCLUDE_FROM_ALL ${src})
  add_dependencies(funphase_bench ${name})
  target_link_libraries(${name} PRIVATE ${FUNPHASE_BENCH_LIBS} benchmark::benchmark)
  funphase_link_jemalloc(${name})
  target_compile_definitions(${name} PRIVATE FUNPHASE_SHARED_DATA="${FUNPHASE_SHARED_DATA}")
  funphase_target_settings(${name})
  set_target_properties(${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bench)
endforeach()
