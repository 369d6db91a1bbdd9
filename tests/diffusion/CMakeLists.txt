funphase_add_test(diffusion_test
  SOURCES phase_transform_test.cpp schedule_test.cpp dit_test.cpp context_sampling_test.cpp trainer_test.cpp
  DEPENDS funphase_diffusion)
