funphase_add_test(core_test NO_TORCH
  SOURCES atomic_file_test.cpp progress_test.cpp preset_path_test.cpp json_reader_test.cpp cpu_quota_test.cpp ../support/torch_free_test.cpp
  DEPENDS funphase_core)
