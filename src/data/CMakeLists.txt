# Every .cpp here belongs to the data module (synthetic.cpp included), so a
# new source file joins without editing this list.
file(GLOB FUNPHASE_DATA_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
funphase_add_module(data SOURCES ${FUNPHASE_DATA_SOURCES} DEPENDS funphase_io funphase_motion)
