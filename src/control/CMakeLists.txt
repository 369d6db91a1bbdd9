# The neural motion controller (paper §5.3): mixture-of-experts network,
# per-frame features, paths, training runs and autoregressive generation.
funphase_add_module(control
  SOURCES controller.cpp features.cpp path.cpp controller_config.cpp controller_run.cpp generate.cpp
  DEPENDS funphase_eval funphase_train funphase_data funphase_nn funphase_motion funphase_core)
