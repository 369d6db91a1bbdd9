# eval_test: the eval module's tests (metrics, tables, PCA floor, style
# classifier, generation, super-resolution and zoo metrics).
if(TARGET funphase_eval)
  funphase_add_test(eval_test
    SOURCES evaluation_test.cpp generation_metrics_test.cpp metrics_test.cpp pca_method_test.cpp
            style_classifier_test.cpp superres_test.cpp zoo_metrics_test.cpp
    DEPENDS funphase_eval)
endif()
