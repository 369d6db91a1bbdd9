funphase_add_test(nn_test
  SOURCES graph_encoding_test.cpp time_encoding_test.cpp config_test.cpp attention_test.cpp
          phase_layer_test.cpp local_time_reader_test.cpp frame_interpolation_test.cpp funphase_model_test.cpp
          funphase_latent_options_test.cpp
  DEPENDS funphase_nn)
funphase_add_test(deepphase_nn_test
  SOURCES deepphase_test.cpp
  DEPENDS funphase_nn)
