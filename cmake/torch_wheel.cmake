# LibTorch from a PyTorch 2.x wheel, without the wheel's CMake config.
#
# FUNPHASE_TORCH_WHEEL is the wheel's `torch` package folder (what
# `python -c "import torch, os; print(os.path.dirname(torch.__file__))"`
# prints). PyPI's Linux wheels are CUDA builds, and their TorchConfig.cmake
# calls enable_language(CUDA), which needs nvcc even to build for the CPU;
# the wheel itself carries everything a C++ program needs (headers, libtorch,
# and the CUDA runtime it was built with, in site-packages/nvidia). So the
# target is defined here by hand: the same include folders, libraries and ABI
# flag TorchConfig.cmake would give. Defines TORCH_LIBRARIES, TORCH_CXX_FLAGS
# and Torch_VERSION as find_package(Torch) does.
#
# FUNPHASE_TORCH_WHEEL_CUDA=ON links the CUDA half too (libtorch_cuda,
# kept with --no-as-needed: its kernels register themselves when it loads,
# and nothing refers to it by symbol), for --device cuda.
set(_wheel "${FUNPHASE_TORCH_WHEEL}")
if(NOT EXISTS "${_wheel}/include/torch/csrc/api/include/torch/torch.h" OR NOT EXISTS "${_wheel}/lib/libtorch_cpu.so")
  message(FATAL_ERROR "FUNPHASE_TORCH_WHEEL=${_wheel}: not the torch package of a PyTorch wheel "
                      "(no include/torch/csrc/api/include/torch/torch.h or lib/libtorch_cpu.so)")
endif()
option(FUNPHASE_TORCH_WHEEL_CUDA "Link the wheel's CUDA libraries (for --device cuda)" OFF)

set(_version_header "${_wheel}/include/torch/headeronly/version.h")
if(NOT EXISTS "${_version_header}")
  set(_version_header "${_wheel}/include/torch/csrc/api/include/torch/version.h")
endif()
file(STRINGS "${_version_header}" _version_lines REGEX "#define TORCH_VERSION_(MAJOR|MINOR|PATCH) ")
foreach(_line ${_version_lines})
  if(_line MATCHES "TORCH_VERSION_(MAJOR|MINOR|PATCH) ([0-9]+)")
    set(_torch_${CMAKE_MATCH_1} ${CMAKE_MATCH_2})
  endif()
endforeach()
set(Torch_VERSION "${_torch_MAJOR}.${_torch_MINOR}.${_torch_PATCH}")

add_library(funphase_torch_wheel INTERFACE)
target_include_directories(funphase_torch_wheel SYSTEM INTERFACE "${_wheel}/include"
                           "${_wheel}/include/torch/csrc/api/include")
set(_libs "${_wheel}/lib/libtorch_cpu.so" "${_wheel}/lib/libc10.so")
if(FUNPHASE_TORCH_WHEEL_CUDA)
  target_link_options(funphase_torch_wheel INTERFACE "-Wl,--no-as-needed")
  list(APPEND _libs "${_wheel}/lib/libtorch_cuda.so" "${_wheel}/lib/libc10_cuda.so")
endif()
list(APPEND _libs "${_wheel}/lib/libtorch.so")
target_link_libraries(funphase_torch_wheel INTERFACE ${_libs})
# Wheels since PyTorch 2.7 are built with the C++11 ABI, as Debian's
# GoogleTest and Google Benchmark are; older ones used the old ABI, which
# does not link with them.
if(Torch_VERSION VERSION_LESS 2.7)
  message(FATAL_ERROR "FUNPHASE_TORCH_WHEEL: LibTorch ${Torch_VERSION} is older than 2.7; wheels before 2.7 use the "
                      "pre-C++11 ABI, which does not link with Debian's GoogleTest. Use a 2.7 or newer wheel.")
endif()
set(TORCH_CXX_FLAGS "-D_GLIBCXX_USE_CXX11_ABI=1")
target_compile_options(funphase_torch_wheel INTERFACE ${TORCH_CXX_FLAGS})
set(TORCH_LIBRARIES funphase_torch_wheel)
if(FUNPHASE_TORCH_WHEEL_CUDA)
  message(STATUS "LibTorch ${Torch_VERSION} (with CUDA) from the wheel at ${_wheel}")
else()
  message(STATUS "LibTorch ${Torch_VERSION} (CPU) from the wheel at ${_wheel}")
endif()
