# libFuzzer targets for the parsers that read files users download (issue 14):
# the BVH reader, the dataset cache decoder, the model config reader and the
# phases file reader.
# A project of its own, built with clang (scripts/fuzz.sh, `make fuzz`):
#   cmake -S fuzz -B build-fuzz -DCMAKE_CXX_COMPILER=clang++-14 -DFUNPHASE_BUILD=$PWD/build
# The code under test is compiled here with coverage and sanitizers; what it
# calls beyond that (torch, the rest of a module) links from the main build's
# static libraries, uninstrumented.
cmake_minimum_required(VERSION 3.18)
project(funphase_fuzz CXX)
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
  message(FATAL_ERROR "the fuzz targets need clang (libFuzzer): -DCMAKE_CXX_COMPILER=clang++-14")
endif()
if(NOT FUNPHASE_BUILD)
  message(FATAL_ERROR "set FUNPHASE_BUILD to the main build folder (its static libraries are linked)")
endif()
get_filename_component(ROOT ${CMAKE_CURRENT_SOURCE_DIR}/.. ABSOLUTE)
set(SANITIZE -fsanitize=address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer)

# fuzz_target(NAME DRIVER SOURCES... [TORCH] [LIBS ...]): the driver and the
# sources under test get coverage; LIBS are main-build module names.
function(fuzz_target name driver)
  cmake_parse_arguments(ARG "TORCH" "" "SOURCES;LIBS" ${ARGN})
  add_executable(${name} ${driver} ${ARG_SOURCES})
  target_include_directories(${name} PRIVATE ${ROOT}/include ${ROOT}/src/data ${ROOT}/src/io)
  target_compile_options(${name} PRIVATE -g -O1 -fsanitize=fuzzer-no-link ${SANITIZE})
  set_source_files_properties(${driver} TARGET_DIRECTORY ${name} PROPERTIES COMPILE_OPTIONS -fsanitize=fuzzer)
  target_link_options(${name} PRIVATE -fsanitize=fuzzer ${SANITIZE})
  foreach(lib ${ARG_LIBS})
    target_link_libraries(${name} PRIVATE ${FUNPHASE_BUILD}/src/${lib}/libfunphase_${lib}.a)
  endforeach()
  if(ARG_TORCH)
    target_link_libraries(${name} PRIVATE ${TORCH_LIBRARIES})
  endif()
endfunction()

# The BVH reader and writer need no LibTorch.
fuzz_target(fuzz_bvh bvh_fuzz.cpp
  SOURCES ${ROOT}/src/io/bvh.cpp ${ROOT}/src/io/bvh_lexer.cpp ${ROOT}/src/io/bvh_reader.cpp
          ${ROOT}/src/io/bvh_writer.cpp ${ROOT}/src/core/error.cpp ${ROOT}/src/core/atomic_file.cpp)

find_package(Torch REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
fuzz_target(fuzz_cache cache_fuzz.cpp SOURCES ${ROOT}/src/data/clip_bytes.cpp TORCH
  LIBS data motion io core)
fuzz_target(fuzz_config config_fuzz.cpp SOURCES ${ROOT}/src/nn/config.cpp TORCH
  LIBS nn motion core)
fuzz_target(fuzz_phases phases_fuzz.cpp SOURCES ${ROOT}/src/train/phases_json.cpp TORCH
  LIBS train core)
foreach(t fuzz_cache fuzz_config fuzz_phases)
  target_include_directories(${t} PRIVATE ${TORCH_INCLUDE_DIRS})
  target_link_libraries(${t} PRIVATE nlohmann_json::nlohmann_json)
endforeach()

# Not a fuzzer: writes fuzz_cache's seed (the cache files on disk carry a
# checksum, so the decoder is fuzzed on its payload, seeded from real clips).
add_executable(cache_seed cache_seed.cpp)
target_include_directories(cache_seed PRIVATE ${ROOT}/include ${TORCH_INCLUDE_DIRS})
target_link_libraries(cache_seed PRIVATE ${FUNPHASE_BUILD}/src/data/libfunphase_data.a
  ${FUNPHASE_BUILD}/src/motion/libfunphase_motion.a ${FUNPHASE_BUILD}/src/io/libfunphase_io.a
  ${FUNPHASE_BUILD}/src/core/libfunphase_core.a ${TORCH_LIBRARIES})
