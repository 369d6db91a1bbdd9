#include "launch.h"

#include <arpa/inet.h>
#include <netinet/in.h>
#include <signal.h>
#include <spawn.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <chrono>
#include <cstring>
#include <string>
#include <vector>

#include "funphase/core/error.h"

extern char** environ;  // NOLINT: POSIX

namespace funphase::cli {
namespace {

// A TCP port on 127.0.0.1 that was free a moment ago (what torchrun's
// standalone mode does): the primary's TCPStore binds it right after.
int free_local_port() {
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  if (fd < 0) throw Error(std::string("--nproc: cannot open a socket: ") + std::strerror(errno));
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  addr.sin_port = 0;
  socklen_t len = sizeof addr;
  if (::bind(fd, reinterpret_cast<sockaddr*>(&addr), sizeof addr) != 0 ||
      ::getsockname(fd, reinterpret_cast<sockaddr*>(&addr), &len) != 0) {
    const std::string why = std::strerror(errno);
    ::close(fd);
    throw Error("--nproc: cannot find a free port on 127.0.0.1: " + why);
  }
  ::close(fd);
  return ntohs(addr.sin_port);
}

// This process's environment without the variables a rank gets anew.
std::vector<std::string> inherited_environment() {
  static const char* const kOwn[] = {"RANK=",        "LOCAL_RANK=",  "WORLD_SIZE=",
                                     "LOCAL_WORLD_SIZE=",        "MASTER_ADDR=", "MASTER_PORT=",
                                     "FUNPHASE_LAUNCHED_NPROC=", "FUNPHASE_LAUNCHER_PID="};
  std::vector<std::string> env;
  for (char** e = environ; *e; ++e) {
    bool own = false;
    for (const char* prefix : kOwn) own = own || std::strncmp(*e, prefix, std::strlen(prefix)) == 0;
    if (!own) env.emplace_back(*e);
  }
  return env;
}

int exit_code_of(int status) {
  if (WIFEXITED(status)) return WEXITSTATUS(status);
  if (WIFSIGNALED(status)) return 128 + WTERMSIG(status);
  return 1;
}

// What rank `rank` of `nproc` on this machine gets: `base`, then torchrun's
// variables and the two that tie it to this launcher.
std::vector<std::string> rank_environment(const std::vector<std::string>& base, int rank, int nproc, int port) {
  std::vector<std::string> env = base;
  env.push_back("RANK=" + std::to_string(rank));
  env.push_back("LOCAL_RANK=" + std::to_string(rank));
  env.push_back("WORLD_SIZE=" + std::to_string(nproc));
  env.push_back("LOCAL_WORLD_SIZE=" + std::to_string(nproc));
  env.push_back("MASTER_ADDR=127.0.0.1");
  env.push_back("MASTER_PORT=" + std::to_string(port));
  env.push_back("FUNPHASE_LAUNCHED_NPROC=" + std::to_string(nproc));  // main() lets the rank through
  env.push_back("FUNPHASE_LAUNCHER_PID=" + std::to_string(::getpid()));  // the rank stops when we do
  return env;
}

// Starts `nproc` copies of this binary with `argv`, each with its rank's
// environment and the signal mask `attr` sets. When one cannot start, the
// ranks already running are killed and reaped, and funphase::Error is thrown
// (any other exception is passed on after the same clean-up).
std::vector<pid_t> spawn_ranks(int nproc, char** argv, const std::vector<std::string>& base, int port,
                               const posix_spawnattr_t& attr) {
  std::vector<pid_t> ranks;
  ranks.reserve(static_cast<size_t>(nproc));  // push_back after a spawn cannot throw
  try {
    for (int rank = 0; rank < nproc; ++rank) {
      std::vector<std::string> env = rank_environment(base, rank, nproc, port);
      std::vector<char*> envp;
      for (auto& e : env) envp.push_back(e.data());
      envp.push_back(nullptr);
      pid_t pid = 0;
      const int rc = ::posix_spawn(&pid, "/proc/self/exe", nullptr, &attr, argv, envp.data());
      if (rc != 0) throw Error("--nproc: cannot start rank " + std::to_string(rank) + ": " + std::strerror(rc));
      ranks.push_back(pid);
    }
  } catch (...) {  // no rank outlives a launcher that could not start them all
    for (pid_t p : ranks) ::kill(p, SIGKILL);
    for (pid_t p : ranks) ::waitpid(p, nullptr, 0);
    throw;
  }
  return ranks;
}

// How long ranks asked to stop (SIGTERM) get before SIGKILL.
constexpr int kGraceSeconds = 20;

}  // namespace

int launch_local_group(int nproc, char** argv) {
  const int port = free_local_port();
  const std::vector<std::string> base = inherited_environment();
  // SIGINT, SIGTERM and SIGCHLD are blocked here and taken one at a time by
  // sigtimedwait below, so none is lost between two checks; the ranks start
  // with this process's original mask.
  sigset_t handled, original;
  sigemptyset(&handled);
  sigaddset(&handled, SIGINT);
  sigaddset(&handled, SIGTERM);
  sigaddset(&handled, SIGCHLD);
  sigprocmask(SIG_BLOCK, &handled, &original);
  posix_spawnattr_t attr;
  posix_spawnattr_init(&attr);
  posix_spawnattr_setsigmask(&attr, &original);
  posix_spawnattr_setflags(&attr, POSIX_SPAWN_SETSIGMASK);
  auto restore = [&] {
    posix_spawnattr_destroy(&attr);
    sigprocmask(SIG_SETMASK, &original, nullptr);
  };

  std::vector<pid_t> ranks;
  auto signal_all = [&](int sig) {
    for (pid_t pid : ranks)
      if (pid > 0) ::kill(pid, sig);
  };
  try {
    ranks = spawn_ranks(nproc, argv, base, port, attr);
  } catch (...) {
    restore();
    throw;
  }

  int result = 0;
  size_t running = ranks.size();
  bool stopping = false;
  auto deadline = std::chrono::steady_clock::now();
  auto stop_all = [&](int sig) {
    signal_all(sig);
    if (!stopping) deadline = std::chrono::steady_clock::now() + std::chrono::seconds(kGraceSeconds);
    stopping = true;
  };
  while (running > 0) {
    // Reap every rank that ended.
    for (;;) {
      int status = 0;
      const pid_t pid = ::waitpid(-1, &status, WNOHANG);
      if (pid <= 0) break;
      for (size_t i = 0; i < ranks.size(); ++i) {
        if (ranks[i] != pid) continue;
        ranks[i] = -1;
        --running;
        const int code = exit_code_of(status);
        if (code != 0 && result == 0) {
          result = code;
          if (running > 0) {
            std::fprintf(stderr, "funphase: rank %zu of %d exited with code %d; stopping the other ranks\n", i, nproc,
                         code);
            stop_all(SIGTERM);
          }
        }
      }
    }
    if (running == 0) break;
    if (stopping && std::chrono::steady_clock::now() >= deadline) signal_all(SIGKILL);
    timespec wait{1, 0};
    siginfo_t info;
    const int sig = ::sigtimedwait(&handled, &info, &wait);
    if (sig == SIGINT || sig == SIGTERM) stop_all(sig);  // passed on; SIGKILL after the grace period
  }
  restore();
  return result;
}

}  // namespace funphase::cli
