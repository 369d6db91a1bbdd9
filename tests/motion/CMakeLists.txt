funphase_add_test(motion_test
  SOURCES rotation_test.cpp quaternion_test.cpp skeleton_test.cpp kinematics_test.cpp contacts_test.cpp
  DEPENDS funphase_motion)
