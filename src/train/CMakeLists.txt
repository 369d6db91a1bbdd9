funphase_add_module(train
  SOURCES schedule.cpp losses.cpp checkpoint.cpp run_folder.cpp same_statistics.cpp run.cpp training_loop.cpp step_driver.cpp query_targets.cpp trainer.cpp prepared_clip.cpp clip_codec.cpp inbetween_eval.cpp
          deepphase_run.cpp deepphase_trainer.cpp
  DEPENDS funphase_data funphase_nn funphase_motion funphase_runtime funphase_core)
