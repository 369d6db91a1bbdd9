funphase_add_module(nn
  SOURCES graph_encoding.cpp time_encoding.cpp config.cpp attention.cpp perceiver.cpp phase_layer.cpp
          funphase_model.cpp deepphase.cpp
  DEPENDS funphase_core)
