funphase_add_module(io
  SOURCES bvh.cpp bvh_lexer.cpp bvh_reader.cpp bvh_writer.cpp
  DEPENDS funphase_core)
