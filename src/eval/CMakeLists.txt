# Every .cpp here belongs to the eval module (reconstruction metrics,
# evaluation tables, style classifier, generation metrics), so a new source
# file joins without editing this list.
file(GLOB FUNPHASE_EVAL_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
if(FUNPHASE_EVAL_SOURCES)
  set(FUNPHASE_EVAL_DEPENDS funphase_train funphase_data funphase_nn funphase_motion funphase_core)
  if(TARGET funphase_diffusion)
    list(PREPEND FUNPHASE_EVAL_DEPENDS funphase_diffusion)
  endif()
  funphase_add_module(eval SOURCES ${FUNPHASE_EVAL_SOURCES} DEPENDS ${FUNPHASE_EVAL_DEPENDS})
endif()
