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

// Parses "cpu", "cuda", "cuda:N" or "auto" (CUDA when available, else CPU).
// Throws funphase::Error for anything else, or for "cuda" when no CUDA device
// is present.
c10::Device parse_device(const std::string& spec);

}  // namespace funphase
