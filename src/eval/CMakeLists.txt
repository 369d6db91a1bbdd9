# The eval module: reconstruction metrics and tables, in-betweening and
# super-resolution tables, the PCA floor, the style classifier, generation
# and zoo metrics.
set(FUNPHASE_EVAL_DEPENDS funphase_train funphase_data funphase_nn funphase_motion funphase_core)
if(TARGET funphase_diffusion)
  list(PREPEND FUNPHASE_EVAL_DEPENDS funphase_diffusion)
endif()
funphase_add_module(eval
  SOURCES evaluation.cpp evaluation_report.cpp generation_eval.cpp generation_metrics.cpp inbetween_table.cpp
          methods.cpp metrics.cpp pca_method.cpp style_classifier.cpp style_training.cpp superres.cpp
          zoo_metrics.cpp
  DEPENDS ${FUNPHASE_EVAL_DEPENDS})
