funphase_add_module(core
  SOURCES error.cpp atomic_file.cpp runtime.cpp progress.cpp)
