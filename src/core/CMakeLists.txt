# The torch-free base (with io): errors, atomic files, progress, presets, JSON,
# the CPU quota of the process's cgroup.
funphase_add_module(core NO_TORCH
  SOURCES error.cpp atomic_file.cpp progress.cpp preset_path.cpp cpu_quota.cpp)
# find_preset_file() falls back to the source tree's presets (every module's
# preset loader goes through it).
target_compile_definitions(funphase_core PRIVATE FUNPHASE_CONFIG_SOURCE_DIR="${PROJECT_SOURCE_DIR}/configs")
