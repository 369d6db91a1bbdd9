# Seeing results: the web viewer's server (Debian's libcpp-httplib-dev, a
# compiled library whose pkg-config flags must match its build), gnuplot
# plots and cairo + ffmpeg videos.
find_package(PkgConfig REQUIRED)
pkg_check_modules(CAIRO REQUIRED IMPORTED_TARGET cairo)
pkg_check_modules(HTTPLIB REQUIRED IMPORTED_TARGET GLOBAL cpp-httplib)
funphase_add_module(viz
  SOURCES process.cpp plots.cpp stick_video.cpp viewer.cpp
  DEPENDS funphase_train funphase_data funphase_motion funphase_core PkgConfig::CAIRO)
target_link_libraries(funphase_viz PRIVATE PkgConfig::HTTPLIB)
# Last place find_web_dir() looks: the web/ folder of the source tree.
target_compile_definitions(funphase_viz PRIVATE FUNPHASE_WEB_SOURCE_DIR="${PROJECT_SOURCE_DIR}/web")
