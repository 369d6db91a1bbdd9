// Runs the ranks of one c10d process group as threads of the test process:
// each thread joins through a FileStore in a fresh folder (no TCP port to
// collide with another test), and the first exception of any rank is
// rethrown after all have finished.
#pragma once

#include <exception>
#include <filesystem>
#include <functional>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "funphase/runtime/process_group.h"
#include "support/test_paths.h"

namespace funphase::testing {

inline void run_ranks(int world_size, const std::string& name, const std::function<void(ProcessGroup&)>& body) {
  const auto dir = temp_dir(name);
  std::vector<std::thread> threads;
  std::exception_ptr first;
  std::mutex guard;
  for (int rank = 0; rank < world_size; ++rank) {
    threads.emplace_back([&, rank] {
      try {
        ProcessGroupOptions o;
        o.rank = rank;
        o.world_size = world_size;
        o.init_method = "file://" + (dir / "store").string();
        o.timeout = std::chrono::seconds(60);
        ProcessGroup group(o);
        body(group);
      } catch (...) {
        std::lock_guard<std::mutex> lock(guard);
        if (!first) first = std::current_exception();
      }
    });
  }
  for (auto& t : threads) t.join();
  if (first) std::rethrow_exception(first);
}

}  // namespace funphase::testing
