# control_test: the mixture-of-experts network and its configs, the
# features, and training and driving on the synthetic gait.
if(TARGET funphase_control)
  funphase_add_test(control_test
    SOURCES controller_test.cpp features_test.cpp training_test.cpp
    DEPENDS funphase_control)
endif()
