funphase_add_module(data
  SOURCES clip.cpp clip_bytes.cpp bvh_edit.cpp loaders.cpp resample.cpp sides.cpp canonical.cpp mirror.cpp split.cpp dataset.cpp dataset_statistics.cpp
          dataset_meta.cpp batch.cpp cache.cpp sources.cpp synthetic.cpp synthetic_styles.cpp synthetic_dataset.cpp
  DEPENDS funphase_io funphase_motion)
# fuzz/ compiles clip_bytes.cpp itself (instrumented) and links the rest of
# this library: the file must stay an archive member of its own, outside the
# unity batches, or its definitions would come twice.
set_source_files_properties(clip_bytes.cpp PROPERTIES SKIP_UNITY_BUILD_INCLUSION ON)
