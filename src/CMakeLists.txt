# Modules in dependency order (FUNPHASE_MODULES, cmake/funphase.cmake); each
# src/<module>/CMakeLists.txt declares its library with funphase_add_module().
foreach(module ${FUNPHASE_MODULES})
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${module}/CMakeLists.txt)
    add_subdirectory(${module})
  endif()
endforeach()
