// Process-wide runtime choices: torch's thread count and the compute device.
#pragma once

#include <string>

#include <c10/core/Device.h>

namespace funphase {

// Sets torch's intra-op thread count. threads <= 0 means "one per available
// CPU core" (std::thread::hardware_concurrency, honouring the process's CPU
// affinity). Debian's libtorch otherwise starts with a single thread.
// Returns the count in effect.
int configure_threads(int threads = 0);
// The intra-op thread count in effect (what the last configure_threads set).
int thread_count();
// The CPUs this process may run on: its affinity mask (so `taskset -c 0`
// gives 1), std::thread::hardware_concurrency where that cannot be read;
// at least 1.
int usable_cpus();

// Parses "cpu", "cuda", "cuda:N" or "auto" (CUDA when available, else CPU).
// Throws funphase::Error for anything else, or for "cuda" when no CUDA device
// is present.
c10::Device parse_device(const std::string& spec);

}  // namespace funphase
