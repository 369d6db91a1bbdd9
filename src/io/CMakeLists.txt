# BVH read/write, torch-free (bvh.h uses motion::Skeleton's plain fields only).
funphase_add_module(io NO_TORCH
  SOURCES bvh.cpp bvh_lexer.cpp bvh_reader.cpp bvh_writer.cpp
  DEPENDS funphase_core)
