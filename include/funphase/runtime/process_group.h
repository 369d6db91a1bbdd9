// Data-parallel training on PyTorch's own distributed engine (c10d): every
// process holds a whole replica of the model and draws its own windows, and
// before each optimizer step the gradients are averaged over the processes,
// as torch.nn.parallel.DistributedDataParallel does. The processes meet
// through a c10d store and exchange tensors over c10d's Gloo backend (CPU
// tensors; it stages CUDA tensors through the host).
//
// How processes find each other follows torch.distributed's env:// method,
// the variables torchrun sets for every process it starts:
//   RANK         this process's index, 0 .. WORLD_SIZE-1 (0 is the primary)
//   WORLD_SIZE   how many processes train together
//   MASTER_ADDR  host of the primary, which serves the c10d TCPStore
//   MASTER_PORT  the store's TCP port
//   LOCAL_RANK   index on this machine (picks cuda:LOCAL_RANK for --device cuda)
// Under torchrun's elastic agent (TORCHELASTIC_USE_AGENT_STORE=True) the
// agent already serves the store on MASTER_PORT: every process is then a
// client, under the prefix /worker/attempt_<TORCHELASTIC_RESTART_COUNT>, as
// torch.distributed does.
// The Gloo transport binds GLOO_SOCKET_IFNAME's interface when that is set,
// the loopback address when MASTER_ADDR is local, else the address the host
// name resolves to (what torch.distributed does).
//
// Built only where c10d's Gloo headers are present (Debian's libgloo-dev, the
// gloo that Debian's libtorch links); elsewhere process_groups_available()
// is false and joining a group throws funphase::Error saying so.
#pragma once

#include <chrono>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <torch/nn/module.h>
#include <torch/types.h>

namespace funphase {

struct ProcessGroupOptions {
  int rank = 0;        // 0 .. world_size-1
  int world_size = 1;  // >= 1
  int local_rank = 0;  // index on this machine (LOCAL_RANK), for picking a GPU
  // Where the group meets: "env://" reads master_addr and master_port (a
  // TCPStore served by rank 0, or by torchrun's agent); "file://PATH" uses a
  // c10d FileStore at PATH, for processes of one machine (no port; the
  // tests' choice).
  std::string init_method = "env://";
  std::string master_addr = "127.0.0.1";
  int master_port = 29500;
  bool agent_store = false;  // torchrun's agent serves the store (all ranks are clients)
  int restart_count = 0;     // torchrun's TORCHELASTIC_RESTART_COUNT: the store prefix
  // How long joining, and every collective after it, may wait for the other
  // processes before failing with an error. The primary's validation and
  // checkpoints run while the others wait at the next step's gradients, so
  // it must cover the slowest of them.
  std::chrono::seconds timeout{1800};
};

// Whether this build can join process groups (c10d with Gloo).
bool process_groups_available();

// The error text of a collective `what` ("allreduce") that failed with c10d's
// or Gloo's `detail`: "process group (rank R of N): what failed: detail",
// plus a pointer to the other processes' output where `detail` says a peer
// closed or reset the connection or a write found the pipe broken (a peer
// that stopped is seen so, not as the timeout).
std::string collective_failure_message(const ProcessGroupOptions& o, const std::string& what,
                                       const std::string& detail);

// The group described by torchrun's variables (above): nullopt when
// WORLD_SIZE is unset. Throws funphase::Error naming the variable when one
// is malformed or missing (not an integer, RANK outside [0, WORLD_SIZE),
// MASTER_PORT outside 1..65535, WORLD_SIZE above 1 without MASTER_ADDR).
// FUNPHASE_PROCESS_GROUP_TIMEOUT (seconds) sets the timeout.
std::optional<ProcessGroupOptions> process_group_from_environment();

// One process's membership in a group. Every collective below must be called
// by every process of the group, in the same order, or they all wait until
// the timeout and fail. Once every process has joined, one that exits
// instead (its own error, a kill) closes its connections, and the others'
// next collective fails within moments with an error that says another
// process stopped. Joining ignores SIGPIPE for the process, so that a write
// to a peer that has gone is such an error and not a silent death.
class ProcessGroup {
 public:
  // Joins the group: blocks until all world_size processes have joined.
  // Throws funphase::Error when this build has no Gloo, when the options are
  // out of range, or when the others do not come within the timeout.
  explicit ProcessGroup(const ProcessGroupOptions& options);
  ~ProcessGroup();
  ProcessGroup(const ProcessGroup&) = delete;
  ProcessGroup& operator=(const ProcessGroup&) = delete;

  int rank() const { return options_.rank; }
  int world_size() const { return options_.world_size; }
  bool primary() const { return options_.rank == 0; }
  const ProcessGroupOptions& options() const { return options_; }

  // Copies the primary's parameters and buffers into every other process's
  // `module` (same architecture everywhere), so that all replicas start equal.
  void broadcast_from_primary(torch::nn::Module& module);

  // Replaces the gradient of every tensor of `params` by its mean over the
  // processes (one all-reduce per dtype and device, over a flat copy). A
  // parameter without a gradient on some processes counts as zero there;
  // one without a gradient on every process keeps none (the optimizer skips
  // it, as in one process). A NaN or infinity anywhere reaches every
  // process: the step is skipped everywhere or nowhere. With one process
  // nothing changes.
  void average_gradients(const std::vector<torch::Tensor>& params);

  // Makes every gradient of `params` NaN (creating it where missing): what a
  // process whose loss is not finite contributes to average_gradients.
  static void poison_gradients(const std::vector<torch::Tensor>& params);

  // Whether every process holds exactly the primary's parameters and
  // floating buffers (the primary's are broadcast and compared for equality,
  // so NaN never agrees; the same answer on every process).
  bool replicas_agree(torch::nn::Module& module);

  // The mean, the minimum and the maximum of one number over the processes.
  double mean(double value);
  double min(double value);
  double max(double value);

  // Waits until every process has called it.
  void barrier();

 private:
  struct Impl;
  ProcessGroupOptions options_;
  std::unique_ptr<Impl> impl_;
};

// The process group this process trains in: set once by the command line
// (from torchrun's environment, or `funphase --nproc N`) before it trains;
// null in a single process. Trainers pass it to the step driver.
std::shared_ptr<ProcessGroup> default_process_group();
void set_default_process_group(std::shared_ptr<ProcessGroup> group);

}  // namespace funphase
