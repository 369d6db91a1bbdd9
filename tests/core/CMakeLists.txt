funphase_add_test(core_test
  SOURCES atomic_file_test.cpp runtime_test.cpp progress_test.cpp preset_path_test.cpp json_reader_test.cpp
  DEPENDS funphase_core)
