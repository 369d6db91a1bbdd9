# Modules in dependency order; each src/<module>/CMakeLists.txt declares its
# library with funphase_add_module().
foreach(module core io runtime motion data nn train diffusion eval viz control)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${module}/CMakeLists.txt)
    add_subdirectory(${module})
  endif()
endforeach()
