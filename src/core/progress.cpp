#include "funphase/core/progress.h"

#include <unistd.h>

#include <algorithm>
#include <cmath>

namespace funphase {

Progress::Progress(std::string label, int64_t first, int64_t total, std::FILE* out, int64_t plain_every)
    : label_(std::move(label)),
      first_(first),
      total_(std::max<int64_t>(total, 1)),
      out_(out),
      plain_every_(std::max<int64_t>(plain_every, 1)),
      tty_(out != nullptr && ::isatty(::fileno(out)) != 0),
      start_(std::chrono::steady_clock::now()),
      last_draw_(start_) {}

double Progress::elapsed_seconds() const {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
}

std::string Progress::format_duration(double seconds) {
  if (!std::isfinite(seconds) || seconds < 0) return "?";
  auto s = static_cast<int64_t>(std::llround(seconds));
  char buf[32];
  if (s >= 3600) {
    std::snprintf(buf, sizeof buf, "%lldh%02lldm", static_cast<long long>(s / 3600), static_cast<long long>(s / 60 % 60));
  } else {
    std::snprintf(buf, sizeof buf, "%lldm%02llds", static_cast<long long>(s / 60), static_cast<long long>(s % 60));
  }
  return buf;
}

void Progress::update(int64_t step, const std::string& extra) {
  if (!out_) return;
  const int64_t done = step + 1;
  const double elapsed = elapsed_seconds();
  const double rate = (done - first_) / std::max(elapsed, 1e-9);
  const double eta = (total_ - done) / std::max(rate, 1e-9);
  const bool last = done >= total_;
  if (tty_) {
    auto now = std::chrono::steady_clock::now();
    if (!last && now - last_draw_ < std::chrono::milliseconds(100)) return;
    last_draw_ = now;
    const int width = 24;
    const int filled = static_cast<int>(width * static_cast<double>(done) / total_);
    std::string bar(static_cast<size_t>(std::clamp(filled, 0, width)), '#');
    bar.resize(width, '.');
    std::fprintf(out_, "\r%s [%s] %lld/%lld %s ETA %s   ", label_.c_str(), bar.c_str(), static_cast<long long>(done),
                 static_cast<long long>(total_), extra.c_str(), format_duration(eta).c_str());
  } else if (done % plain_every_ == 0 || last || done == first_ + 1) {
    std::fprintf(out_, "%s step %lld/%lld %s ETA %s\n", label_.c_str(), static_cast<long long>(done),
                 static_cast<long long>(total_), extra.c_str(), format_duration(eta).c_str());
  }
  std::fflush(out_);
}

void Progress::finish(const std::string& extra) {
  if (!out_) return;
  if (tty_) std::fprintf(out_, "\n");
  std::fprintf(out_, "%s done in %s %s\n", label_.c_str(), format_duration(elapsed_seconds()).c_str(), extra.c_str());
  std::fflush(out_);
}

}  // namespace funphase
