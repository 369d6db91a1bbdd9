funphase_add_test(io_test NO_TORCH
  SOURCES bvh_reader_test.cpp bvh_errors_test.cpp bvh_writer_test.cpp bvh_data_test.cpp ../support/torch_free_test.cpp
  DEPENDS funphase_io)
