// funphase view: serves the web viewer (web/) with the given BVH files and
// the results JSON beside them on 127.0.0.1 until Ctrl-C.
#include <pthread.h>
#include <signal.h>
#include <unistd.h>

#include <cstdio>
#include <thread>

#include "command.h"
#include "funphase/core/error.h"
#include "funphase/viz/viewer.h"

namespace funphase::cli::cmd_view {
namespace {

struct Args {
  std::vector<std::string> paths;
  int port = 0;
  std::string web_dir;
};

std::function<int()> setup(CLI::App& sub) {
  auto a = std::make_shared<Args>();
  sub.add_option("paths", a->paths, "BVH files, folders of BVH files, results .json files")->required();
  sub.add_option("--port", a->port, "port on 127.0.0.1 (0: any free port)")->capture_default_str();
  sub.add_option("--web-dir", a->web_dir,
                 "folder of the viewer page (default: $FUNPHASE_WEB_DIR, else web/ beside the build)");
  return [a] {
    if (a->port < 0 || a->port > 65535) throw Error("--port: port " + std::to_string(a->port) + " out of range (0 to 65535)");
    auto files = viz::collect_viewer_files(a->paths);
    const auto web = viz::find_web_dir(a->web_dir);
    viz::ViewerServer server(web, files);
    // Ctrl-C / SIGTERM stop the server cleanly: the signals are blocked in
    // every thread (httplib's workers inherit the mask) and one thread waits
    // for them.
    sigset_t stop_signals;
    sigemptyset(&stop_signals);
    sigaddset(&stop_signals, SIGINT);
    sigaddset(&stop_signals, SIGTERM);
    pthread_sigmask(SIG_BLOCK, &stop_signals, nullptr);
    server.bind(a->port);
    std::thread waiter([&] {
      int sig = 0;
      sigwait(&stop_signals, &sig);
      server.stop();
    });
    std::printf("viewer: %s (%zu BVH, %zu results JSON; Ctrl-C stops)\n", server.url().c_str(), files.bvh.size(),
                files.results.size());
    std::fflush(stdout);
    server.listen();
    ::kill(::getpid(), SIGTERM);  // wakes the waiter if listen() ended by itself
    waiter.join();
    return 0;
  };
}

}  // namespace

FUNPHASE_COMMAND("view", "Show BVH files side by side in the web viewer (serves 127.0.0.1)", 96, setup);

}  // namespace funphase::cli::cmd_view
