// `funphase view`: a local web server (Debian's cpp-httplib) for the viewer
// page in web/ (three.js from npm, served from web/node_modules: no network
// at run time), the BVH files to show and the results JSON beside them.
//
// Routes: /            the page (web/index.html) and its assets (web/*)
//         /api/files   {"bvh": [{"id", "name", "bytes"}], "results": [{"id", "name"}]} (names, no paths)
//         /bvh/<id>    one BVH file as given (the page handles its quirks)
//         /results/<id> one results JSON
// Only 127.0.0.1 is bound: the files are the user's, never exposed. Requests
// whose Host is not 127.0.0.1:<port> or localhost:<port> get 403 (a DNS
// rebinding page sends its own name); an id that names no file gets 404.
#pragma once

#include <filesystem>
#include <memory>
#include <string>
#include <vector>

namespace funphase::viz {

// Where the viewer's files live at run time, the first that holds
// index.html: `override_dir` (--web-dir), $FUNPHASE_WEB_DIR, then relative to
// the executable <exe>/../../web (build/bin/funphase in a checkout) and
// <exe>/../share/funphase/web (an install), then the source tree this was
// built from. Throws funphase::Error listing where it looked, or saying that
// web/node_modules lacks three.js (run scripts/setup.sh, i.e. npm ci).
std::filesystem::path find_web_dir(const std::string& override_dir = "");

struct ViewerFiles {
  std::vector<std::filesystem::path> bvh;      // in the order given
  std::vector<std::filesystem::path> results;  // results.json / metrics.json beside them, at most 1 MiB
                                               // each, and any .json named on the command line
};

// Expands `paths`: a BVH file is taken as is, a folder gives its *.bvh files
// (sorted, not recursive), a .json is a results file; every folder holding a
// BVH also contributes the results funphase writes there (results.json,
// metrics.json; not over 1 MiB), never other JSON of the folder. Throws funphase::Error naming a path that
// does not exist, is of another type, or when no BVH is found.
ViewerFiles collect_viewer_files(const std::vector<std::string>& paths);

class ViewerServer {
 public:
  ViewerServer(std::filesystem::path web_dir, ViewerFiles files);
  ~ViewerServer();
  ViewerServer(const ViewerServer&) = delete;
  ViewerServer& operator=(const ViewerServer&) = delete;

  // Binds 127.0.0.1:`port` (0 = a free port) and returns the port. Throws
  // funphase::Error when the port is taken.
  int bind(int port);
  // Serves until stop() is called (from another thread). bind() first.
  void listen();
  void stop();
  std::string url() const;  // "http://127.0.0.1:<port>/"

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace funphase::viz
