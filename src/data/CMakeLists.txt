# Every .cpp here belongs to the data module (synthetic.cpp included), so a
# new source file joins without editing this list.
file(GLOB FUNPHASE_DATA_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
funphase_add_module(data SOURCES ${FUNPHASE_DATA_SOURCES} DEPENDS funphase_io funphase_motion)
# fuzz/ compiles clip_bytes.cpp itself (instrumented) and links the rest of
# this library: the file must stay an archive member of its own, outside the
# unity batches, or its definitions would come twice.
set_source_files_properties(clip_bytes.cpp PROPERTIES SKIP_UNITY_BUILD_INCLUSION ON)
