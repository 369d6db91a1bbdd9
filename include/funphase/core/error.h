// Errors that reach a user. Every failure caused by input (a file, a flag, a
// config) is reported as a funphase::Error whose message names the place
// (file and line where known) and the problem, in one line, so the CLI can
// print it and exit non-zero. Programming errors stay TORCH_CHECK / asserts.
#pragma once

#include <cstdint>
#include <stdexcept>
#include <string>

namespace funphase {

class Error : public std::runtime_error {
 public:
  explicit Error(const std::string& message) : std::runtime_error(message) {}
};

// An error at a place in an input file: "<file>:<line>: <problem>".
// line <= 0 means the line is unknown and is left out.
class InputError : public Error {
 public:
  InputError(std::string file, int64_t line, std::string problem);
  const std::string& file() const { return file_; }
  int64_t line() const { return line_; }
  const std::string& problem() const { return problem_; }

 private:
  std::string file_;
  int64_t line_;
  std::string problem_;
};

}  // namespace funphase
