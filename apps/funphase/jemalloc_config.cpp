// jemalloc's options, read by jemalloc itself at start-up (its documented
// `malloc_conf` symbol; ignored when the program runs on another allocator).
//
// Why: by default jemalloc hands freed pages back to the kernel after 10 s
// ("decay"). A training or encoding step frees and re-allocates tensors of
// several MiB thousands of times, so every step paid the page faults of
// fresh, zeroed pages: measured on the 2-core dev machine, `funphase encode`
// of a 952-frame dog clip with its per-frame manifold took 33.7 s (14.5 s
// user, 11.4 s sys) with decay and 5.6 s (3.8 s user, 0.7 s sys) without,
// and 30 training steps 62 s against 16 s.
//
// But never handing pages back ("dirty_decay_ms:-1", the setting before)
// lets a long run grow without bound: jemalloc's freed extents fragment, and
// the small preset on Bandai Namco grew by about 0.35 MB a step, to 22 GB of
// resident memory at step 32,000 of a 48,000-step run, where the 24 GB
// machine began to thrash (docs/training.md). A 60-s decay of dirty pages
// (muzzy pages purged at once) stayed flat at about 300 MB over the same
// steps; 30 steps on mann_dog took 30.1 and 29.2 s against 31.4 and 25.7 s
// with no decay (about 4 s more of system time).
// Linked into the CLI and the benchmarks as an object library
// (funphase_link_jemalloc in cmake/funphase.cmake): a static library's
// unreferenced object would be dropped.
extern "C" {
// NOLINTNEXTLINE: jemalloc looks this name up; it must be a mutable global of C linkage.
const char* malloc_conf = "dirty_decay_ms:60000,muzzy_decay_ms:0";
}
