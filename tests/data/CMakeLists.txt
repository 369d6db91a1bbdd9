# data_test: the data module's unit tests; data_slow_test, labelled slow,
# loads whole folders of ../shared/data.
funphase_add_test(data_test
  SOURCES batch_test.cpp bvh_edit_test.cpp cache_test.cpp canonical_test.cpp clip_test.cpp dataset_test.cpp window_blocks_test.cpp mirror_test.cpp
          loaders_test.cpp resample_test.cpp sources_test.cpp synthetic_test.cpp
  DEPENDS funphase_data)
funphase_add_test(data_slow_test
  SOURCES full_folders_slow_test.cpp
  DEPENDS funphase_data
  LABELS slow)
