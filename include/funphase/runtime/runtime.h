// Process-wide runtime choices: torch's thread count and the compute device.
#pragma once

#include <string>

#include <c10/core/Device.h>

namespace funphase {

// Sets torch's intra-op thread count. threads <= 0 means "one per usable
// CPU" (usable_cpus()). Debian's libtorch otherwise starts with a single
// thread.
// Returns the count in effect.
int configure_threads(int threads = 0);
// The intra-op thread count in effect (what the last configure_threads set).
int thread_count();
// The CPUs this process may run on: its affinity mask (so `taskset -c 0`
// gives 1), std::thread::hardware_concurrency where that cannot be read,
// and no more than its cgroup's CPU quota allows (core/cpu_quota.h: so
// `docker run --cpus 2` gives 2 on a 64-core host); at least 1.
int usable_cpus();

// Parses "cpu", "cuda", "cuda:N" or "auto" (CUDA when available, else CPU).
// Throws funphase::Error for anything else, or for "cuda" when no CUDA device
// is present.
c10::Device parse_device(const std::string& spec);

}  // namespace funphase
