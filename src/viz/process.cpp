#include "funphase/viz/process.h"

#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <sstream>

#include "funphase/core/error.h"

extern char** environ;

namespace funphase::viz {
namespace fs = std::filesystem;

fs::path find_program(const std::string& program) {
  if (program.find('/') != std::string::npos) return ::access(program.c_str(), X_OK) == 0 ? fs::path(program) : fs::path();
  const char* path = std::getenv("PATH");
  std::istringstream dirs(path ? path : "/usr/local/bin:/usr/bin:/bin");
  std::string dir;
  while (std::getline(dirs, dir, ':')) {
    if (dir.empty()) continue;
    fs::path candidate = fs::path(dir) / program;
    if (::access(candidate.c_str(), X_OK) == 0) return candidate;
  }
  return {};
}

namespace {

// Writes what `feed` produces into `fd` (the child's stdin), then closes it.
// A child that exits early closes the pipe: the writer returns false from
// then on, and SIGPIPE is ignored meanwhile so that it cannot kill us.
// Returns what `feed` threw, empty when nothing.
std::string feed_child(int fd, const std::function<void(const std::function<bool(const void*, size_t)>&)>& feed) {
  struct sigaction ignore {}, old {};
  ignore.sa_handler = SIG_IGN;
  ::sigaction(SIGPIPE, &ignore, &old);
  bool open = true;
  auto write_all = [&](const void* data, size_t size) {
    const char* p = static_cast<const char*>(data);
    while (open && size > 0) {
      ssize_t n = ::write(fd, p, size);
      if (n < 0 && errno == EINTR) continue;
      if (n <= 0) {
        open = false;
        break;
      }
      p += n;
      size -= static_cast<size_t>(n);
    }
    return open;
  };
  std::string error;
  try {
    feed(write_all);
  } catch (const std::exception& e) {
    error = e.what();
  }
  ::close(fd);
  ::sigaction(SIGPIPE, &old, nullptr);
  return error;
}

// Up to 64 KB of what the child wrote to `fd` (its stderr file); closes it.
std::string read_back(int fd) {
  std::string text;
  ::lseek(fd, 0, SEEK_SET);
  char buf[4096];
  ssize_t n;
  while ((n = ::read(fd, buf, sizeof buf)) > 0 && text.size() < 65536) text.append(buf, static_cast<size_t>(n));
  ::close(fd);
  return text;
}

// The error for a child that ended with `status`, naming its last message:
// the most useful line is usually the last non-empty one.
Error failure(const std::string& what, const std::string& tool, int status, const std::string& err) {
  std::string line;
  std::istringstream lines(err);
  for (std::string l; std::getline(lines, l);) {
    if (l.find_first_not_of(" \t\r^") != std::string::npos) line = l;
  }
  const std::string code = WIFEXITED(status) ? "exit " + std::to_string(WEXITSTATUS(status))
                                             : "signal " + std::to_string(WTERMSIG(status));
  return Error(what + ": " + tool + " failed (" + code + ")" + (line.empty() ? "" : ": " + line));
}

}  // namespace

void run_program(const std::vector<std::string>& argv, const std::string& what, const std::string& package,
                 const std::function<void(const std::function<bool(const void*, size_t)>&)>& feed) {
  const std::string tool = argv.at(0);
  const fs::path exe = find_program(tool);
  if (exe.empty()) {
    throw Error(what + ": " + tool + " not found on PATH (install Debian's " + package + ": scripts/setup.sh)");
  }
  // stderr goes to an anonymous temporary file: a pipe could fill up and
  // block the child while we are still writing its stdin.
  char err_name[] = "/tmp/funphase_stderr_XXXXXX";
  int err_fd = ::mkstemp(err_name);
  if (err_fd < 0) throw Error(what + ": cannot create a temporary file: " + std::strerror(errno));
  ::unlink(err_name);
  int in_pipe[2] = {-1, -1};
  if (feed && ::pipe2(in_pipe, O_CLOEXEC) != 0) {
    ::close(err_fd);
    throw Error(what + ": cannot create a pipe: " + std::strerror(errno));
  }
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  if (feed) {
    posix_spawn_file_actions_adddup2(&actions, in_pipe[0], 0);
  } else {
    posix_spawn_file_actions_addopen(&actions, 0, "/dev/null", O_RDONLY, 0);
  }
  posix_spawn_file_actions_adddup2(&actions, err_fd, 2);
  posix_spawn_file_actions_addopen(&actions, 1, "/dev/null", O_WRONLY, 0);
  std::vector<char*> args;
  for (const auto& a : argv) args.push_back(const_cast<char*>(a.c_str()));
  args.push_back(nullptr);
  pid_t pid = 0;
  int rc = posix_spawn(&pid, exe.c_str(), &actions, nullptr, args.data(), environ);
  posix_spawn_file_actions_destroy(&actions);
  if (feed) ::close(in_pipe[0]);
  if (rc != 0) {
    if (feed) ::close(in_pipe[1]);
    ::close(err_fd);
    throw Error(what + ": cannot start " + exe.string() + ": " + std::strerror(rc));
  }
  const std::string feed_error = feed ? feed_child(in_pipe[1], feed) : std::string();
  int status = 0;
  while (::waitpid(pid, &status, 0) < 0 && errno == EINTR) {
  }
  const std::string err = read_back(err_fd);
  if (!feed_error.empty()) throw Error(what + ": " + feed_error);
  if (!(WIFEXITED(status) && WEXITSTATUS(status) == 0)) throw failure(what, tool, status, err);
}

}  // namespace funphase::viz
