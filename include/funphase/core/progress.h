// Progress reporting for long work: a one-line bar with step, loss and ETA
// redrawn in place on a terminal, plain lines (one per `plain_every` steps)
// when the output is a pipe or file, so logs stay readable.
#pragma once

#include <chrono>
#include <cstdint>
#include <cstdio>
#include <string>

namespace funphase {

class Progress {
 public:
  // `total` steps counted from `first` (resumed runs start past 0). A null
  // `out` draws nothing (a process that is not the one to speak).
  Progress(std::string label, int64_t first, int64_t total, std::FILE* out = stderr, int64_t plain_every = 50);

  // Reports that `step` (0-based) finished; `extra` is appended, e.g. "loss 0.123".
  void update(int64_t step, const std::string& extra);
  // Ends the line on a terminal; prints the total time.
  void finish(const std::string& extra = "");

  // Seconds since construction.
  double elapsed_seconds() const;
  static std::string format_duration(double seconds);

 private:
  std::string label_;
  int64_t first_, total_;
  std::FILE* out_;
  int64_t plain_every_;
  bool tty_;
  std::chrono::steady_clock::time_point start_;
  std::chrono::steady_clock::time_point last_draw_;
};

}  // namespace funphase
