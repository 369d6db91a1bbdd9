// Anchors the precompiled header (src/pch.h); has no code of its own.
