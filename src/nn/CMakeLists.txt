funphase_add_module(nn
  SOURCES graph_encoding.cpp time_encoding.cpp config.cpp attention.cpp perceiver.cpp phase_layer.cpp
          local_time_reader.cpp frame_interpolation.cpp funphase_model.cpp deepphase.cpp
  DEPENDS funphase_core)
# fuzz/ compiles config.cpp itself (instrumented) and links the rest of this
# library: the file must stay an archive member of its own, outside the unity
# batches, or its definitions would come twice.
set_source_files_properties(config.cpp PROPERTIES SKIP_UNITY_BUILD_INCLUSION ON)
