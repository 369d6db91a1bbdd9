#include "funphase/runtime/runtime.h"

#include <dlfcn.h>
#include <sched.h>

#include <algorithm>
#include <thread>

#include <torch/cuda.h>
#include <ATen/Parallel.h>

#include "funphase/core/cpu_quota.h"
#include "funphase/core/error.h"

namespace funphase {
namespace {

// OpenBLAS (loaded by LibTorch) keeps its own worker threads, one per core
// by default, whatever at::set_num_threads says; idle, they spin on
// sched_yield. A "--threads 1" process then takes two cores, and several
// runs sharing a machine slow each other several-fold. Looked up at run
// time: the library may be absent or another BLAS.
void set_blas_threads(int threads) {
  using SetThreads = void (*)(int);
  if (auto set = reinterpret_cast<SetThreads>(::dlsym(RTLD_DEFAULT, "openblas_set_num_threads"))) set(threads);
}

}  // namespace

int usable_cpus() {
  int cpus = 0;
  cpu_set_t set;
  CPU_ZERO(&set);
  if (sched_getaffinity(0, sizeof(set), &set) == 0) {
    cpus = CPU_COUNT(&set);
  } else {
    cpus = static_cast<int>(std::thread::hardware_concurrency());
  }
  cpus = cpus > 0 ? cpus : 1;
  const int quota = cgroup_cpu_limit();
  return quota > 0 ? std::min(cpus, quota) : cpus;
}

int configure_threads(int threads) {
  if (threads <= 0) threads = usable_cpus();
  at::set_num_threads(threads);
  set_blas_threads(threads);
  return at::get_num_threads();
}

int thread_count() { return at::get_num_threads(); }

c10::Device parse_device(const std::string& spec) {
  if (spec == "auto") return torch::cuda::is_available() ? c10::Device(c10::kCUDA, 0) : c10::Device(c10::kCPU);
  if (spec == "cpu") return c10::Device(c10::kCPU);
  if (spec.rfind("cuda", 0) == 0) {
    if (!torch::cuda::is_available()) throw Error("device '" + spec + "': no CUDA device is available on this machine");
    try {
      return c10::Device(spec);
    } catch (const std::exception&) {
      throw Error("device '" + spec + "': expected cuda or cuda:N");
    }
  }
  throw Error("device '" + spec + "': expected cpu, cuda, cuda:N or auto");
}

}  // namespace funphase
