# One file per subcommand (cmd_*.cpp); each registers itself with the
# registry in command.h, so adding a command touches no other file.
file(GLOB FUNPHASE_COMMAND_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/cmd_*.cpp)
add_executable(funphase main.cpp command.cpp app_common.cpp launch.cpp ${FUNPHASE_COMMAND_SOURCES})
set(FUNPHASE_APP_LIBS funphase_core)
foreach(lib funphase_io funphase_runtime funphase_motion funphase_data funphase_nn funphase_train funphase_diffusion funphase_eval funphase_viz funphase_control)
  if(TARGET ${lib})
    list(APPEND FUNPHASE_APP_LIBS ${lib})
  endif()
endforeach()
target_link_libraries(funphase PRIVATE ${FUNPHASE_APP_LIBS} CLI11::CLI11)
# jemalloc keeps freed pages instead of returning large tensors to the kernel
# every step (measured 2-3x faster training here than glibc malloc).
funphase_link_jemalloc(funphase)
funphase_target_settings(funphase)
set_target_properties(funphase PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
