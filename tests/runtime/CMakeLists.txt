funphase_add_test(runtime_test
  SOURCES runtime_test.cpp safetensors_test.cpp
  DEPENDS funphase_runtime)
