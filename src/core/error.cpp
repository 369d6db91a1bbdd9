#include "funphase/core/error.h"

namespace funphase {
namespace {
std::string format_place(const std::string& file, int64_t line, const std::string& problem) {
  std::string out = file;
  if (line > 0) out += ":" + std::to_string(line);
  return out + ": " + problem;
}
}  // namespace

InputError::InputError(std::string file, int64_t line, std::string problem)
    : Error(format_place(file, line, problem)),
      file_(std::move(file)),
      line_(line),
      problem_(std::move(problem)) {}

}  // namespace funphase
