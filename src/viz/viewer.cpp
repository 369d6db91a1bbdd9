#include "funphase/viz/viewer.h"

#include <unistd.h>

#include <algorithm>
#include <cctype>

#include <httplib.h>
#include <nlohmann/json.hpp>

#include "funphase/core/atomic_file.h"
#include "funphase/core/error.h"

namespace funphase::viz {
namespace fs = std::filesystem;

namespace {

constexpr std::uintmax_t kMaxResultsBytes = 1 << 20;
constexpr std::uintmax_t kMaxServedBytes = std::uintmax_t{1} << 30;  // one BVH file

// The results funphase writes (eval, eval-gen: results.json; train,
// train-controller: metrics.json). Only these are picked up beside the BVH
// files: `view ~/Downloads/x.bvh` must not serve every JSON in Downloads.
bool is_funphase_results_name(const fs::path& p) {
  const std::string name = p.filename().string();
  return name == "results.json" || name == "metrics.json";
}

// The index in a /bvh/<id> or /results/<id> route, or -1 when it names no file
// of `count` (too many digits to be one included).
int64_t file_index(const std::string& digits, size_t count) {
  if (digits.empty() || digits.size() > 9) return -1;
  const int64_t id = std::stoll(digits);
  return id < static_cast<int64_t>(count) ? id : -1;
}

std::string lower_extension(const fs::path& p) {
  std::string e = p.extension().string();
  for (auto& c : e) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return e;
}

fs::path executable_dir() {
  std::error_code ec;
  auto exe = fs::read_symlink("/proc/self/exe", ec);
  return ec ? fs::path() : exe.parent_path();
}

}  // namespace

fs::path find_web_dir(const std::string& override_dir) {
  std::vector<fs::path> candidates;
  if (!override_dir.empty()) {
    candidates = {override_dir};
  } else if (const char* env = std::getenv("FUNPHASE_WEB_DIR"); env && *env) {
    candidates = {env};
  } else {
    const fs::path exe = executable_dir();
    if (!exe.empty()) {
      candidates.push_back(exe / ".." / ".." / "web");
      candidates.push_back(exe / ".." / "share" / "funphase" / "web");
    }
#ifdef FUNPHASE_WEB_SOURCE_DIR
    candidates.push_back(FUNPHASE_WEB_SOURCE_DIR);
#endif
  }
  std::string looked;
  for (const auto& c : candidates) {
    if (!fs::exists(c / "index.html")) {
      looked += (looked.empty() ? "" : ", ") + c.lexically_normal().string();
      continue;
    }
    const fs::path dir = fs::weakly_canonical(c);
    if (!fs::exists(dir / "node_modules" / "three" / "build" / "three.module.js")) {
      throw Error(dir.string() + ": the viewer's three.js is missing (node_modules/three); run scripts/setup.sh "
                                 "(npm ci in web/)");
    }
    return dir;
  }
  throw Error("viewer page (index.html) not found in " + looked + "; pass --web-dir or set FUNPHASE_WEB_DIR");
}

ViewerFiles collect_viewer_files(const std::vector<std::string>& paths) {
  ViewerFiles files;
  std::vector<fs::path> folders;
  auto add_folder = [&](const fs::path& dir) {
    auto canon = fs::weakly_canonical(dir);
    if (std::find(folders.begin(), folders.end(), canon) == folders.end()) folders.push_back(canon);
  };
  auto add_unique = [](std::vector<fs::path>& list, const fs::path& p) {
    auto canon = fs::weakly_canonical(p);
    if (std::find(list.begin(), list.end(), canon) == list.end()) list.push_back(canon);
  };
  for (const auto& s : paths) {
    const fs::path p(s);
    if (!fs::exists(p)) throw Error(s + ": no such file or folder");
    if (fs::is_directory(p)) {
      std::vector<fs::path> found;
      for (const auto& e : fs::directory_iterator(p)) {
        if (e.is_regular_file() && lower_extension(e.path()) == ".bvh") found.push_back(e.path());
      }
      std::sort(found.begin(), found.end());
      if (found.empty()) throw Error(s + ": folder holds no .bvh files");
      for (const auto& f : found) add_unique(files.bvh, f);
      add_folder(p);
    } else if (lower_extension(p) == ".bvh") {
      add_unique(files.bvh, p);
      add_folder(p.has_parent_path() ? p.parent_path() : fs::path("."));
    } else if (lower_extension(p) == ".json") {
      add_unique(files.results, p);
    } else {
      throw Error(s + ": not a .bvh file, a .json results file or a folder");
    }
  }
  if (files.bvh.empty()) throw Error("view: no BVH files given");
  for (const auto& dir : folders) {
    std::vector<fs::path> found;
    for (const auto& e : fs::directory_iterator(dir)) {
      if (e.is_regular_file() && is_funphase_results_name(e.path()) && e.file_size() <= kMaxResultsBytes) {
        found.push_back(e.path());
      }
    }
    std::sort(found.begin(), found.end());
    for (const auto& f : found) add_unique(files.results, f);
  }
  return files;
}

struct ViewerServer::Impl {
  fs::path web_dir;
  ViewerFiles files;
  httplib::Server server;
  int port = -1;
};

ViewerServer::ViewerServer(fs::path web_dir, ViewerFiles files) : impl_(std::make_unique<Impl>()) {
  impl_->web_dir = std::move(web_dir);
  impl_->files = std::move(files);
  auto* impl = impl_.get();
  auto& svr = impl->server;
  // DNS rebinding: a page of another site that makes its name resolve to
  // 127.0.0.1 reaches this port with its own name in Host. Only requests
  // addressed to this server by its loopback address or name are answered.
  svr.set_pre_routing_handler([impl](const httplib::Request& req, httplib::Response& res) {
    const std::string host = req.get_header_value("Host");
    const std::string port = ":" + std::to_string(impl->port);
    if (host == "127.0.0.1" + port || host == "localhost" + port) return httplib::Server::HandlerResponse::Unhandled;
    res.status = 403;
    res.set_content("funphase view answers only requests for 127.0.0.1" + port + "\n", "text/plain");
    return httplib::Server::HandlerResponse::Handled;
  });
  svr.Get("/api/files", [impl](const httplib::Request&, httplib::Response& res) {
    nlohmann::json bvh = nlohmann::json::array(), results = nlohmann::json::array();
    for (size_t i = 0; i < impl->files.bvh.size(); ++i) {
      const auto& p = impl->files.bvh[i];
      std::error_code ec;
      auto bytes = fs::file_size(p, ec);
      // Names only: the page has no use for where the user's files are.
      bvh.push_back({{"id", i}, {"name", p.filename().string()}, {"bytes", ec ? 0 : bytes}});
    }
    for (size_t i = 0; i < impl->files.results.size(); ++i) {
      const auto& p = impl->files.results[i];
      results.push_back({{"id", i}, {"name", p.filename().string()}});
    }
    res.set_header("Cache-Control", "no-store");
    res.set_content(nlohmann::json{{"bvh", bvh}, {"results", results}}.dump(), "application/json");
  });
  auto serve_file = [](const std::vector<fs::path>& list, const char* type) {
    return [&list, type](const httplib::Request& req, httplib::Response& res) {
      const int64_t id = file_index(req.matches[1], list.size());
      std::string body;
      bool found = id >= 0;
      try {
        if (found) body = read_file(list[id], kMaxServedBytes);
      } catch (const Error&) {
        found = false;  // gone or grown since start-up: as absent as a wrong id
      }
      if (!found) {
        res.status = 404;
        res.set_content("no such file", "text/plain");
        return;
      }
      res.set_content(body, type);
      res.set_header("Cache-Control", "no-store");
    };
  };
  svr.Get(R"(/bvh/(\d+))", serve_file(impl->files.bvh, "text/plain; charset=utf-8"));
  svr.Get(R"(/results/(\d+))", serve_file(impl->files.results, "application/json"));
  if (!svr.set_mount_point("/", impl->web_dir.string())) {
    throw Error(impl->web_dir.string() + ": cannot serve this folder");
  }
}

ViewerServer::~ViewerServer() { stop(); }

int ViewerServer::bind(int port) {
  if (port < 0 || port > 65535) throw Error("view: port " + std::to_string(port) + " out of range (0 to 65535)");
  if (port == 0) {
    impl_->port = impl_->server.bind_to_any_port("127.0.0.1");
  } else {
    impl_->port = impl_->server.bind_to_port("127.0.0.1", port) ? port : -1;
  }
  if (impl_->port <= 0) throw Error("view: cannot listen on 127.0.0.1:" + std::to_string(port) + " (port in use?)");
  return impl_->port;
}

void ViewerServer::listen() {
  if (impl_->port <= 0) throw Error("view: bind() before listen()");
  impl_->server.listen_after_bind();
}

void ViewerServer::stop() {
  if (impl_ && impl_->server.is_running()) impl_->server.stop();
}

std::string ViewerServer::url() const { return "http://127.0.0.1:" + std::to_string(impl_->port) + "/"; }

}  // namespace funphase::viz
