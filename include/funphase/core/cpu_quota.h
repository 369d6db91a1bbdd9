// The CPU time a cgroup allows this process (docker run --cpus, a Kubernetes
// CPU limit, systemd's CPUQuota=): a quota of Q microseconds per period of
// P microseconds is Q/P CPUs' worth, whatever the affinity mask says. A
// process that starts one thread per visible core under such a limit is
// throttled in bursts; runtime::usable_cpus() takes the smaller of the two.
#pragma once

#include <filesystem>
#include <string>

namespace funphase {

// Whole CPUs for a quota of quota_us per period_us, rounded up (1.5 CPUs'
// worth gives 2 threads, as the JVM and .NET round); 0 (no limit) when
// quota_us <= 0 (cgroup v1's -1) or period_us <= 0.
int cpus_for_quota(long long quota_us, long long period_us);

// The CPU limit of the cgroup this process is in, and of every cgroup
// above it (the smallest wins), in whole CPUs; 0 when none is set or none
// can be read. root: where cgroupfs is mounted (/sys/fs/cgroup);
// self_cgroup: the text of /proc/self/cgroup, whose lines are
// "id:controllers:path". cgroup v2 ("0::path") reads root/path/cpu.max
// ("max 100000" or "200000 100000"); v1 (a line whose controllers include
// "cpu") reads cpu.cfs_quota_us and cpu.cfs_period_us under
// root/CONTROLLERS/path (the line's own list, "cpu,cpuacct") or
// root/cpu/path. Inside a container the path named may not exist
// under root (a host path); folders that do not exist are skipped, so the
// container's own root, reached by walking up, is still read. Unreadable
// or malformed files count as no limit: this sizes thread pools, and must
// not stop a program.
int cgroup_cpu_limit(const std::filesystem::path& root, const std::string& self_cgroup);

// cgroup_cpu_limit for this process: /sys/fs/cgroup and /proc/self/cgroup.
int cgroup_cpu_limit();

}  // namespace funphase
