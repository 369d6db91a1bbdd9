funphase_add_test(train_test
  SOURCES schedule_test.cpp losses_test.cpp checkpoint_test.cpp trainer_test.cpp
  DEPENDS funphase_train)
