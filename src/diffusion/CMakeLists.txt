funphase_add_module(diffusion
  SOURCES config.cpp phase_transform.cpp schedule.cpp dit.cpp context_sampling.cpp trainer.cpp generate.cpp
  DEPENDS funphase_train funphase_data funphase_nn funphase_motion funphase_core)
