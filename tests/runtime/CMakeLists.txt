funphase_add_test(runtime_test
  SOURCES runtime_test.cpp safetensors_test.cpp process_group_test.cpp precision_test.cpp
  DEPENDS funphase_runtime)
if(FUNPHASE_PROCESS_GROUPS)
  # This build has c10d Gloo: ProcessGroup.ThisBuildHasGloo holds it to that.
  target_compile_definitions(runtime_test PRIVATE FUNPHASE_EXPECT_PROCESS_GROUPS=1)
endif()
