#include "funphase/core/cpu_quota.h"

#include <gtest/gtest.h>

#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <string>

namespace fs = std::filesystem;
using namespace funphase;

namespace {

// A cgroupfs laid out under a temporary folder, one file at a time.
class FakeCgroupfs : public ::testing::Test {
 protected:
  void SetUp() override {
    root_ = fs::temp_directory_path() / ("funphase_cpu_quota_" + std::to_string(::getpid()));
    fs::remove_all(root_);
    fs::create_directories(root_);
  }
  void TearDown() override { fs::remove_all(root_); }
  void write(const std::string& relative, const std::string& text) {
    fs::create_directories((root_ / relative).parent_path());
    std::ofstream(root_ / relative) << text;
  }
  fs::path root_;
};

TEST(CpusForQuota, RoundsUpAndReadsNoQuotaAsNoLimit) {
  EXPECT_EQ(cpus_for_quota(200000, 100000), 2);
  EXPECT_EQ(cpus_for_quota(150000, 100000), 2);  // 1.5 CPUs' worth
  EXPECT_EQ(cpus_for_quota(50000, 100000), 1);
  EXPECT_EQ(cpus_for_quota(100000, 100000), 1);
  EXPECT_EQ(cpus_for_quota(-1, 100000), 0);  // cgroup v1: no quota
  EXPECT_EQ(cpus_for_quota(100000, 0), 0);
}

TEST_F(FakeCgroupfs, V2ReadsTheProcessesCgroupAndTheSmallestAboveIt) {
  write("user.slice/cpu.max", "300000 100000\n");
  write("user.slice/job/cpu.max", "max 100000\n");
  EXPECT_EQ(cgroup_cpu_limit(root_, "0::/user.slice/job\n"), 3);  // the parent's 3 CPUs bind the child
  write("user.slice/job/cpu.max", "150000 100000\n");
  EXPECT_EQ(cgroup_cpu_limit(root_, "0::/user.slice/job\n"), 2);
  write("user.slice/cpu.max", "max 100000\n");
  write("user.slice/job/cpu.max", "max 100000\n");
  EXPECT_EQ(cgroup_cpu_limit(root_, "0::/user.slice/job\n"), 0);
}

TEST_F(FakeCgroupfs, V2InsideAContainerWalksUpToItsOwnRoot) {
  // The container sees its own cgroup at the mount's root, while
  // /proc/self/cgroup may still name the host's path.
  write("cpu.max", "250000 100000\n");
  EXPECT_EQ(cgroup_cpu_limit(root_, "0::/system.slice/docker-0123.scope\n"), 3);
  EXPECT_EQ(cgroup_cpu_limit(root_, "0::/\n"), 3);
}

TEST_F(FakeCgroupfs, V1ReadsTheCpuControllersQuotaAndPeriod) {
  write("cpu,cpuacct/docker/abc/cpu.cfs_quota_us", "400000\n");
  write("cpu,cpuacct/docker/abc/cpu.cfs_period_us", "100000\n");
  const std::string self = "12:memory:/docker/abc\n4:cpu,cpuacct:/docker/abc\n1:name=systemd:/docker/abc\n";
  EXPECT_EQ(cgroup_cpu_limit(root_, self), 4);
  write("cpu,cpuacct/docker/abc/cpu.cfs_quota_us", "-1\n");
  EXPECT_EQ(cgroup_cpu_limit(root_, self), 0);
  // The memory controller's line names no cpu: its files are never read.
  write("memory/docker/abc/cpu.cfs_quota_us", "100000\n");
  write("memory/docker/abc/cpu.cfs_period_us", "100000\n");
  EXPECT_EQ(cgroup_cpu_limit(root_, self), 0);
}

TEST_F(FakeCgroupfs, V1FindsACoMountedControllerAndIgnoresPathsAboveTheMount) {
  write("cpu,cpuacct,cpuset/job/cpu.cfs_quota_us", "200000\n");
  write("cpu,cpuacct,cpuset/job/cpu.cfs_period_us", "100000\n");
  EXPECT_EQ(cgroup_cpu_limit(root_, "3:cpu,cpuacct,cpuset:/job\n"), 2);
  write("cpu.max", "300000 100000\n");
  fs::create_directories(root_ / "inner");
  EXPECT_EQ(cgroup_cpu_limit(root_ / "inner", "0::/../..\n"), 0);  // never reads root_/cpu.max
}

TEST_F(FakeCgroupfs, NothingReadableOrMalformedIsNoLimit) {
  EXPECT_EQ(cgroup_cpu_limit(root_, ""), 0);
  EXPECT_EQ(cgroup_cpu_limit(root_, "0::/missing/folder\n"), 0);
  EXPECT_EQ(cgroup_cpu_limit(root_ / "no-such-mount", "0::/\n1:cpu:/\n"), 0);
  write("cpu.max", "lots 100000\n");
  EXPECT_EQ(cgroup_cpu_limit(root_, "0::/\n"), 0);
  write("cpu.max", "200000\n");  // no period
  EXPECT_EQ(cgroup_cpu_limit(root_, "0::/\n"), 0);
  EXPECT_EQ(cgroup_cpu_limit(root_, "garbage without colons\n"), 0);
}

}  // namespace
