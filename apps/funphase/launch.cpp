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
#include <cstring>
#include <string>
#include <vector>

#include "funphase/core/error.h"

extern char** environ;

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
  static const char* const kOwn[] = {"RANK=",        "LOCAL_RANK=",  "WORLD_SIZE=", "LOCAL_WORLD_SIZE=",
                                     "MASTER_ADDR=", "MASTER_PORT=", "FUNPHASE_LAUNCHED_NPROC="};
  std::vector<std::string> env;
  for (char** e = environ; *e; ++e) {
    bool own = false;
    for (const char* prefix : kOwn) own = own || std::strncmp(*e, prefix, std::strlen(prefix)) == 0;
    if (!own) env.emplace_back(*e);
  }
  return env;
}

volatile sig_atomic_t g_forward_signal = 0;
void remember_signal(int sig) { g_forward_signal = sig; }

int exit_code_of(int status) {
  if (WIFEXITED(status)) return WEXITSTATUS(status);
  if (WIFSIGNALED(status)) return 128 + WTERMSIG(status);
  return 1;
}

}  // namespace

int launch_local_group(int nproc, char** argv) {
  const int port = free_local_port();
  const std::vector<std::string> base = inherited_environment();
  std::vector<pid_t> ranks;
  // Catch SIGINT/SIGTERM to pass them on instead of dying first: waitpid
  // returns EINTR and the loop forwards the signal.
  struct sigaction forward{};
  forward.sa_handler = remember_signal;
  sigemptyset(&forward.sa_mask);
  sigaction(SIGINT, &forward, nullptr);
  sigaction(SIGTERM, &forward, nullptr);
  auto stop_all = [&](int sig) {
    for (pid_t pid : ranks)
      if (pid > 0) ::kill(pid, sig);
  };
  for (int rank = 0; rank < nproc; ++rank) {
    std::vector<std::string> env = base;
    env.push_back("RANK=" + std::to_string(rank));
    env.push_back("LOCAL_RANK=" + std::to_string(rank));
    env.push_back("WORLD_SIZE=" + std::to_string(nproc));
    env.push_back("LOCAL_WORLD_SIZE=" + std::to_string(nproc));
    env.push_back("MASTER_ADDR=127.0.0.1");
    env.push_back("MASTER_PORT=" + std::to_string(port));
    env.push_back("FUNPHASE_LAUNCHED_NPROC=" + std::to_string(nproc));  // main() lets the rank through
    std::vector<char*> envp;
    for (auto& e : env) envp.push_back(e.data());
    envp.push_back(nullptr);
    pid_t pid = 0;
    const int rc = ::posix_spawn(&pid, "/proc/self/exe", nullptr, nullptr, argv, envp.data());
    if (rc != 0) {
      stop_all(SIGTERM);
      for (pid_t p : ranks) ::waitpid(p, nullptr, 0);
      throw Error("--nproc: cannot start rank " + std::to_string(rank) + ": " + std::strerror(rc));
    }
    ranks.push_back(pid);
  }
  int result = 0;
  size_t running = ranks.size();
  while (running > 0) {
    int status = 0;
    const pid_t pid = ::waitpid(-1, &status, 0);
    if (pid < 0) {
      if (errno == EINTR) {
        if (g_forward_signal) stop_all(g_forward_signal);
        continue;
      }
      break;
    }
    int rank = -1;
    for (size_t i = 0; i < ranks.size(); ++i)
      if (ranks[i] == pid) rank = static_cast<int>(i);
    if (rank < 0) continue;
    ranks[static_cast<size_t>(rank)] = -1;
    --running;
    const int code = exit_code_of(status);
    if (code != 0 && result == 0) {
      result = code;
      if (running > 0) {
        std::fprintf(stderr, "funphase: rank %d of %d exited with code %d; stopping the other ranks\n", rank, nproc,
                     code);
        stop_all(SIGTERM);
      }
    }
  }
  return result;
}

}  // namespace funphase::cli
