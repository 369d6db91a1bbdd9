funphase_add_module(motion
  SOURCES rotation.cpp quaternion.cpp skeleton.cpp kinematics.cpp contacts.cpp
  DEPENDS funphase_core)
