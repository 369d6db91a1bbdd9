# Shared compile settings for every funphase target.

# Torch's headers are heavy (about 20 s per translation unit): every target
# reuses one precompiled header built from src/pch.h.
if(FUNPHASE_TORCH)
  add_library(funphase_pch OBJECT ${PROJECT_SOURCE_DIR}/src/pch.cpp)
  target_link_libraries(funphase_pch PUBLIC ${TORCH_LIBRARIES} nlohmann_json::nlohmann_json)
  target_include_directories(funphase_pch PUBLIC ${PROJECT_SOURCE_DIR}/include)
  target_precompile_headers(funphase_pch PRIVATE ${PROJECT_SOURCE_DIR}/src/pch.h)
endif()

# The modules in dependency order (docs/architecture.md); src/ and tests/
# add a folder per module. Without LibTorch, the torch-free base alone.
if(FUNPHASE_TORCH)
  set(FUNPHASE_MODULES core io runtime motion data nn train diffusion eval viz control)
else()
  set(FUNPHASE_MODULES core io)
endif()

# funphase_target_settings(TARGET [NO_TORCH]): warnings, the torch PCH and
# the unity batches. NO_TORCH targets (the torch-free base: core, io and their
# tests) skip the PCH, whose torch headers would cost them 15-20 s a file, and
# take only torch's C++ ABI flag, so that their std::string and std::vector
# match the ones of the torch-linked code that calls them.
function(funphase_target_settings target)
  cmake_parse_arguments(ARG "NO_TORCH" "" "" ${ARGN})
  target_compile_options(${target} PRIVATE -Wall -Wextra -Wno-unused-parameter)
  if(CMAKE_CXX_STANDARD GREATER_EQUAL 20 AND CMAKE_CXX_COMPILER_ID STREQUAL "GNU" AND
     CMAKE_CXX_COMPILER_VERSION VERSION_LESS 13)
    # GCC 12 in C++20 mode warns -Wrestrict inside libstdc++'s own
    # std::string operator+ (GCC bug 105329, fixed in 13): not our code.
    target_compile_options(${target} PRIVATE -Wno-restrict)
  endif()
  if(FUNPHASE_WERROR)
    target_compile_options(${target} PRIVATE -Werror)
  endif()
  if(NOT ARG_NO_TORCH AND NOT FUNPHASE_TORCH)
    message(FATAL_ERROR "${target} needs LibTorch, and this tree is configured with FUNPHASE_TORCH=OFF")
  endif()
  if(ARG_NO_TORCH)
    separate_arguments(torch_abi_flags UNIX_COMMAND "${TORCH_CXX_FLAGS}")
    target_compile_options(${target} PUBLIC ${torch_abi_flags})
  else()
    target_precompile_headers(${target} REUSE_FROM funphase_pch)
  endif()
  if(FUNPHASE_UNITY_BUILD)
    set_target_properties(${target} PROPERTIES UNITY_BUILD ON UNITY_BUILD_BATCH_SIZE ${FUNPHASE_UNITY_BATCH})
  endif()
endfunction()

# jemalloc for the executables that train and infer: the CLI and the
# benchmarks. It keeps freed pages instead of returning a step's large
# tensors to the kernel (apps/funphase/jemalloc_config.cpp holds its options
# and says why). The options file is compiled once, as an object library, and
# needs no torch. The test binaries stay on glibc's malloc, whose heap checks
# catch many double frees: jemalloc made them no faster (docs/building.md).
# Where jemalloc is missing the executables use glibc's.
find_library(JEMALLOC_LIBRARY NAMES jemalloc)
if(JEMALLOC_LIBRARY)
  add_library(funphase_jemalloc OBJECT ${PROJECT_SOURCE_DIR}/apps/funphase/jemalloc_config.cpp)
  target_link_libraries(funphase_jemalloc INTERFACE ${JEMALLOC_LIBRARY})
  funphase_target_settings(funphase_jemalloc NO_TORCH)
  set_target_properties(funphase_jemalloc PROPERTIES EXCLUDE_FROM_ALL ON)  # built for the executables that link it
endif()
# funphase_link_jemalloc(TARGET): an executable allocates with jemalloc and
# its options (a linked object library adds its object to the executable).
function(funphase_link_jemalloc target)
  if(TARGET funphase_jemalloc)
    target_link_libraries(${target} PRIVATE funphase_jemalloc)
  endif()
endfunction()

# funphase_add_module(NAME SOURCES ... DEPENDS ... [NO_TORCH]): a static
# library funphase_<NAME> whose public headers live in include/funphase/<NAME>/.
# NO_TORCH: the module neither includes nor links LibTorch (nor may any
# module it depends on).
function(funphase_add_module name)
  cmake_parse_arguments(ARG "NO_TORCH" "" "SOURCES;DEPENDS" ${ARGN})
  add_library(funphase_${name} STATIC ${ARG_SOURCES})
  target_include_directories(funphase_${name} PUBLIC ${PROJECT_SOURCE_DIR}/include)
  if(ARG_NO_TORCH)
    target_link_libraries(funphase_${name} PUBLIC ${ARG_DEPENDS} nlohmann_json::nlohmann_json Threads::Threads)
    funphase_target_settings(funphase_${name} NO_TORCH)
  else()
    target_link_libraries(funphase_${name} PUBLIC ${ARG_DEPENDS} ${TORCH_LIBRARIES}
                          nlohmann_json::nlohmann_json Threads::Threads)
    funphase_target_settings(funphase_${name})
  endif()
endfunction()

# funphase_test_optimization(TARGET): FUNPHASE_TEST_OPTIMIZATION for a test
# binary or test helper, after (so in place of) the build type's -O3. Only
# in the Release configuration (a generator expression, so multi-config
# generators get it there alone), and only when the Release flags optimize
# at -O1..-O3: -O0 and -Os define macros (__NO_INLINE__, __OPTIMIZE_SIZE__)
# that would make the shared precompiled header invalid.
if(FUNPHASE_TEST_OPTIMIZATION AND NOT FUNPHASE_TEST_OPTIMIZATION MATCHES "^-O[123]$")
  message(FATAL_ERROR "FUNPHASE_TEST_OPTIMIZATION=${FUNPHASE_TEST_OPTIMIZATION}: expected -O1, -O2, -O3 or empty "
                      "(the test binaries share the precompiled header, whose optimization macros must match)")
endif()
function(funphase_test_optimization target)
  if(FUNPHASE_TEST_OPTIMIZATION AND CMAKE_CXX_FLAGS_RELEASE MATCHES "-O[123]")
    target_compile_options(${target} PRIVATE $<$<CONFIG:Release>:${FUNPHASE_TEST_OPTIMIZATION}>)
  endif()
endfunction()

# funphase_add_test(NAME SOURCES ... DEPENDS ... [LABELS ...] [COST SECONDS] [NO_TORCH]):
# one GoogleTest binary per module, registered as one ctest entry. NO_TORCH:
# for the torch-free modules; the binary starts without loading libtorch.
# COST: its expected seconds, so that a fresh build folder (no timings from
# an earlier ctest yet, as in CI) starts the longest tests first instead of
# leaving one to run alone at the end.
function(funphase_add_test name)
  cmake_parse_arguments(ARG "NO_TORCH" "TIMEOUT;COST" "SOURCES;DEPENDS;LABELS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_DEPENDS} GTest::gtest GTest::gtest_main)
  target_include_directories(${name} PRIVATE ${PROJECT_SOURCE_DIR}/tests)
  if(ARG_NO_TORCH)
    funphase_target_settings(${name} NO_TORCH)
  else()
    funphase_target_settings(${name})
  endif()
  funphase_test_optimization(${name})
  target_compile_definitions(${name} PRIVATE
    FUNPHASE_SHARED_DATA="${FUNPHASE_SHARED_DATA}"
    FUNPHASE_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  if(NOT ARG_TIMEOUT)
    set(ARG_TIMEOUT 600)
  endif()
  if(NOT ARG_LABELS)
    set(ARG_LABELS unit)
  endif()
  # One ctest entry per binary: every process start loads libtorch (seconds
  # on a busy 2-core machine), so one process per TEST would cost minutes.
  # Run a binary with --gtest_filter to pick single tests.
  add_test(NAME ${name} COMMAND ${name} --gtest_brief=1
           WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})
  # ctest runs one test process per core (-j): a process that also spread
  # its tensor ops over every core would oversubscribe them, and OpenMP's
  # spinning threads then wait on each other (measured: nn_test 12.6 s with
  # two threads beside one busy core, 2.4 s with one, on the 2.x wheel's
  # OpenMP). One thread each, as the funphase CLI's own default.
  set_tests_properties(${name} PROPERTIES LABELS "${ARG_LABELS}" TIMEOUT ${ARG_TIMEOUT}
                       ENVIRONMENT "OMP_NUM_THREADS=1;OPENBLAS_NUM_THREADS=1;MKL_NUM_THREADS=1")
  if(ARG_COST)
    set_tests_properties(${name} PROPERTIES COST ${ARG_COST})
  endif()
endfunction()

# Real motion capture lives beside the checkout and is never committed.
if(NOT FUNPHASE_SHARED_DATA)
  get_filename_component(FUNPHASE_SHARED_DATA "${PROJECT_SOURCE_DIR}/../shared/data" ABSOLUTE)
endif()
