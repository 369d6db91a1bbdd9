funphase_add_module(nn
  SOURCES graph_encoding.cpp time_encoding.cpp config.cpp attention.cpp perceiver.cpp phase_layer.cpp
          funphase_model.cpp deepphase.cpp
  DEPENDS funphase_core)
# load_preset() falls back to the source tree's presets.
target_compile_definitions(funphase_nn PRIVATE FUNPHASE_CONFIG_SOURCE_DIR="${PROJECT_SOURCE_DIR}/configs")
