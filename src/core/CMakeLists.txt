funphase_add_module(core
  SOURCES error.cpp atomic_file.cpp runtime.cpp progress.cpp preset_path.cpp)
# find_preset_file() falls back to the source tree's presets (every module's
# preset loader goes through it).
target_compile_definitions(funphase_core PRIVATE FUNPHASE_CONFIG_SOURCE_DIR="${PROJECT_SOURCE_DIR}/configs")
