cmake_minimum_required(VERSION 3.18)
project(funphase VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()

option(FUNPHASE_BUILD_TESTS "Build the GoogleTest suite" ON)
# The phase known answers (label known-answer) train models for minutes: a
# tree whose ctest leaves them out (CI's 2.x tree, scripts/ci-torch2.sh) need
# not compile them either.
option(FUNPHASE_KNOWN_ANSWER_TESTS "Build the phase known-answer tests (with FUNPHASE_BUILD_TESTS)" ON)
option(FUNPHASE_BUILD_BENCH "Define the Google Benchmark targets (built by make bench, not by default)" ON)
# The project's own code builds without a warning (-Wall -Wextra); keep it so.
# Turn off for a compiler newer than the one the tree is checked with.
option(FUNPHASE_WERROR "Treat warnings as errors" ON)
# A unity build compiles each target's sources in batches, so the ~600 MB
# torch precompiled header is loaded once per batch instead of once per file
# (docs/building.md has the measured build times). Turn it off for
# edit-compile loops on one file: -DFUNPHASE_UNITY_BUILD=OFF.
option(FUNPHASE_UNITY_BUILD "Compile each target's sources in batches of FUNPHASE_UNITY_BATCH" ON)
# 0: each target's sources in one batch (measured 1.21x faster from scratch
# than batches of 8, the largest translation unit 40 s; docs/building.md).
set(FUNPHASE_UNITY_BATCH 0 CACHE STRING "Source files per unity batch (0: one batch per target)")
# Test binaries are compiled at -O1 in a Release build: their code calls the
# libraries (which keep -O3) and is run once per `make test`, and at -O1 the
# test targets build 1.28x faster (docs/building.md). Empty: the build
# type's own flags. Only the Release configuration takes it, and only -O1,
# -O2 or -O3, since the test targets share the precompiled header, which
# must see the same optimization macros (cmake/funphase.cmake).
set(FUNPHASE_TEST_OPTIMIZATION "-O1" CACHE STRING "Optimization flag for the test binaries in a Release build (empty: the build type's)")

# OFF: only the torch-free base (core, io: errors, atomic files, JSON
# reading, BVH read/write) and its tests, configured and built on a machine
# without LibTorch (`make test-base`); no CLI, no benchmarks.
option(FUNPHASE_TORCH "Build the LibTorch modules, the CLI and their tests (OFF: the torch-free base alone)" ON)
if(FUNPHASE_TORCH)
  # LibTorch: Debian's libtorch-dev 1.13 by default. Against a PyTorch 2.x
  # wheel: -DFUNPHASE_TORCH_WHEEL=<its torch package folder> (cmake/torch_wheel.cmake
  # says why not its CMake config); `make test-torch2` does it all.
  set(FUNPHASE_TORCH_WHEEL "" CACHE PATH "torch package folder of a PyTorch wheel to build against")
  if(FUNPHASE_TORCH_WHEEL)
    include(cmake/torch_wheel.cmake)
  else()
    find_package(Torch REQUIRED)
  endif()
  # Newer LibTorch headers stop at "#error C++20 or later ... is required";
  # take the standard the LibTorch found asks for (1.13: C++17).
  foreach(dir ${TORCH_INCLUDE_DIRS} "${FUNPHASE_TORCH_WHEEL}/include")
    if(EXISTS "${dir}/ATen/ATen.h")
      file(STRINGS "${dir}/ATen/ATen.h" _needs_cxx20 REGEX "C\\+\\+20 or later")
      if(_needs_cxx20)
        set(CMAKE_CXX_STANDARD 20)
      endif()
    endif()
  endforeach()
  message(STATUS "funphase: LibTorch ${Torch_VERSION}, C++${CMAKE_CXX_STANDARD}")
else()
  message(STATUS "funphase: the torch-free base only (core, io), C++${CMAKE_CXX_STANDARD}")
endif()
find_package(nlohmann_json 3 REQUIRED)
if(FUNPHASE_TORCH)
  find_package(CLI11 REQUIRED)
endif()
find_package(Threads REQUIRED)

include(cmake/funphase.cmake)

# The library is one static archive per module, in dependency order
# (see docs/architecture.md): a module only links the ones before it.
add_subdirectory(src)
if(FUNPHASE_TORCH)
  add_subdirectory(apps/funphase)
endif()

if(FUNPHASE_BUILD_TESTS)
  find_package(GTest REQUIRED)
  enable_testing()
  add_subdirectory(tests)
endif()
# The benchmarks are not part of the default build: `make bench` builds the
# target funphase_bench (see bench/CMakeLists.txt).
if(FUNPHASE_BUILD_BENCH AND FUNPHASE_TORCH)
  find_package(benchmark REQUIRED)
  add_subdirectory(bench)
else()
  add_custom_target(funphase_bench
    COMMAND ${CMAKE_COMMAND} -E echo "benchmarks are off in this build folder (FUNPHASE_BUILD_BENCH=OFF or FUNPHASE_TORCH=OFF)"
    COMMAND ${CMAKE_COMMAND} -E false)
endif()
