# What the process asks of LibTorch: threads, device, the version it was built
# against, tensor values as plain numbers, tensors in the safetensors layout,
# and process groups for data-parallel training (c10d).
# The first module that links torch.
funphase_add_module(runtime
  SOURCES runtime.cpp safetensors.cpp process_group.cpp precision.cpp
  DEPENDS funphase_core)

# c10d's Gloo backend (runtime/process_group.h). Its header includes gloo's
# own, which Debian ships as libgloo-dev: the gloo its libtorch links. A
# PyTorch wheel carries gloo inside libtorch_cpu without headers, and gloo
# headers of another version would not match it, so against a wheel process
# groups stay off unless FUNPHASE_GLOO_INCLUDE names the headers of the gloo
# that wheel was built with.
set(FUNPHASE_GLOO_INCLUDE "" CACHE PATH "gloo headers for c10d process groups (found automatically for Debian's LibTorch)")
set(gloo_include "${FUNPHASE_GLOO_INCLUDE}")
if(NOT gloo_include AND NOT FUNPHASE_TORCH_WHEEL)
  find_path(FUNPHASE_GLOO_HEADERS gloo/context.h)
  if(FUNPHASE_GLOO_HEADERS)
    set(gloo_include "${FUNPHASE_GLOO_HEADERS}")
  endif()
endif()
set(gloo_link "")
if(gloo_include AND NOT FUNPHASE_TORCH_WHEEL)
  find_library(FUNPHASE_GLOO_LIBRARY gloo)
  if(NOT FUNPHASE_GLOO_LIBRARY)
    set(gloo_include "")
  else()
    set(gloo_link "${FUNPHASE_GLOO_LIBRARY}")
  endif()
endif()
# Seen by the tests: where process groups are on, their tests must run.
set(FUNPHASE_PROCESS_GROUPS OFF CACHE INTERNAL "")
if(gloo_include)
  set(FUNPHASE_PROCESS_GROUPS ON CACHE INTERNAL "")
  message(STATUS "funphase: process groups (c10d Gloo) on, gloo headers in ${gloo_include}")
  # This one file sees the gloo headers and the macro, so it skips the shared
  # PCH and the unity batches (a -D the PCH was not built with would void it).
  set_source_files_properties(process_group.cpp PROPERTIES
    COMPILE_DEFINITIONS "FUNPHASE_HAVE_GLOO=1"
    SKIP_PRECOMPILE_HEADERS ON
    SKIP_UNITY_BUILD_INCLUSION ON)
  if(NOT gloo_include STREQUAL "/usr/include")  # a system folder as -isystem breaks #include_next
    set_source_files_properties(process_group.cpp PROPERTIES INCLUDE_DIRECTORIES "${gloo_include}")
  endif()
  target_link_libraries(funphase_runtime PUBLIC ${gloo_link})
else()
  if(FUNPHASE_TORCH_WHEEL)
    message(STATUS "funphase: process groups off (a wheel ships no gloo headers: -DFUNPHASE_GLOO_INCLUDE=<its gloo's headers>)")
  else()
    message(STATUS "funphase: process groups off (no gloo headers: apt install libgloo-dev)")
  endif()
endif()
