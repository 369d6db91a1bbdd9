funphase_add_module(train
  SOURCES schedule.cpp losses.cpp checkpoint.cpp run_folder.cpp same_statistics.cpp run.cpp training_loop.cpp step_driver.cpp query_targets.cpp trainer.cpp training_windows.cpp batch_prefetch.cpp prepared_clip.cpp clip_codec.cpp phases_json.cpp inbetween_eval.cpp
          deepphase_run.cpp deepphase_trainer.cpp
  DEPENDS funphase_data funphase_nn funphase_motion funphase_runtime funphase_core)
# fuzz/ compiles phases_json.cpp itself (instrumented) and links the rest of
# this library: the file must stay an archive member of its own, outside the
# unity batches, or its definitions would come twice.
set_source_files_properties(phases_json.cpp PROPERTIES SKIP_UNITY_BUILD_INCLUSION ON)
