# A Python with torch, for the Python peer (tests/peer) and the torchrun
# agent stand-in (tests/cli): tests that need it are skipped without it.
if(NOT FUNPHASE_PEER_PYTHON)
  # Debian's python3-torch installs for /usr/bin/python3, which may not be the
  # python3 first on PATH (pyenv, a venv).
  if(EXISTS /usr/bin/python3)
    set(FUNPHASE_PEER_PYTHON /usr/bin/python3)
  else()
    find_program(FUNPHASE_PEER_PYTHON python3)
  endif()
endif()
set(FUNPHASE_PEER_PYTHON "${FUNPHASE_PEER_PYTHON}" CACHE FILEPATH "Python with torch for the Python peer")

set(test_folders ${FUNPHASE_MODULES})
if(FUNPHASE_TORCH)
  list(APPEND test_folders apps cli faults peer)
endif()
foreach(module ${test_folders})
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${module}/CMakeLists.txt)
    add_subdirectory(${module})
  endif()
endforeach()
