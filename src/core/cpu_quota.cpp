#include "funphase/core/cpu_quota.h"

#include <algorithm>
#include <fstream>
#include <iterator>
#include <sstream>
#include <vector>

namespace funphase {
namespace fs = std::filesystem;
namespace {

// One cgroup's limit from its folder (0: none, or unreadable).
using FolderLimit = int (*)(const fs::path& folder);

std::string read_text(const fs::path& file) {
  std::ifstream in(file);
  return in ? std::string(std::istreambuf_iterator<char>(in), {}) : std::string();
}

// cgroup v2: cpu.max is "max PERIOD" (no limit) or "QUOTA PERIOD".
int v2_limit(const fs::path& folder) {
  std::istringstream in(read_text(folder / "cpu.max"));
  std::string quota;
  long long period = 0;
  if (!(in >> quota >> period) || quota == "max") return 0;
  try {
    return cpus_for_quota(std::stoll(quota), period);
  } catch (const std::exception&) {
    return 0;
  }
}

// cgroup v1: the quota (-1: none) and the period in two files.
int v1_limit(const fs::path& folder) {
  long long quota = 0, period = 0;
  std::istringstream q(read_text(folder / "cpu.cfs_quota_us")), p(read_text(folder / "cpu.cfs_period_us"));
  if (!(q >> quota) || !(p >> period)) return 0;
  return cpus_for_quota(quota, period);
}

// The smallest limit on the way from mount/path up to mount itself.
int smallest_on_path(const fs::path& mount, const std::string& path, FolderLimit limit) {
  int smallest = 0;
  // A path outside this cgroup namespace ("/../..") names nothing under the
  // mount: start from its root.
  fs::path relative = fs::path(path).relative_path().lexically_normal();
  if (!relative.empty() && *relative.begin() == "..") relative.clear();
  while (true) {
    std::error_code error;
    const fs::path folder = mount / relative;
    if (fs::is_directory(folder, error)) {
      const int here = limit(folder);
      if (here > 0 && (smallest == 0 || here < smallest)) smallest = here;
    }
    if (relative.empty()) return smallest;
    relative = relative.parent_path();
  }
}

bool names_cpu_controller(const std::string& controllers) {
  std::istringstream in(controllers);
  for (std::string name; std::getline(in, name, ',');)
    if (name == "cpu") return true;
  return false;
}

int smaller_limit(int a, int b) { return a == 0 ? b : (b == 0 ? a : std::min(a, b)); }

}  // namespace

int cpus_for_quota(long long quota_us, long long period_us) {
  if (quota_us <= 0 || period_us <= 0) return 0;
  return static_cast<int>((quota_us + period_us - 1) / period_us);
}

int cgroup_cpu_limit(const fs::path& root, const std::string& self_cgroup) {
  int limit = 0;
  std::istringstream lines(self_cgroup);
  for (std::string line; std::getline(lines, line);) {
    const auto first = line.find(':'), second = line.find(':', first + 1);
    if (first == std::string::npos || second == std::string::npos) continue;
    const std::string controllers = line.substr(first + 1, second - first - 1), path = line.substr(second + 1);
    if (line.compare(0, first, "0") == 0 && controllers.empty()) {
      limit = smaller_limit(limit, smallest_on_path(root, path, v2_limit));
    } else if (names_cpu_controller(controllers)) {
      // The controller's folder: usually named by the line's own list
      // ("cpu,cpuacct"), with "cpu" as the common link to it.
      for (const std::string& mount : {controllers, std::string("cpu")})
        limit = smaller_limit(limit, smallest_on_path(root / mount, path, v1_limit));
    }
  }
  return limit;
}

int cgroup_cpu_limit() { return cgroup_cpu_limit("/sys/fs/cgroup", read_text("/proc/self/cgroup")); }

}  // namespace funphase
