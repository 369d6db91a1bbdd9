#include "funphase/runtime/process_group.h"

#include <cerrno>
#include <csignal>
#include <cmath>
#include <cstdlib>
#include <limits>
#include <map>
#include <tuple>
#include <utility>

#include <torch/torch.h>

#include "funphase/core/error.h"

// c10d's Gloo header is guarded by USE_C10D_GLOO, the macro PyTorch's own
// build defines; CMake compiles this file alone (no PCH, no unity batch) with
// FUNPHASE_HAVE_GLOO where the gloo headers were found.
#if FUNPHASE_HAVE_GLOO
#ifndef USE_C10D_GLOO
#define USE_C10D_GLOO 1
#endif
#include <torch/csrc/distributed/c10d/FileStore.hpp>
#include <torch/csrc/distributed/c10d/PrefixStore.hpp>
#include <torch/csrc/distributed/c10d/ProcessGroupGloo.hpp>
#include <torch/csrc/distributed/c10d/TCPStore.hpp>
#endif

namespace funphase {
namespace {

std::string where(const ProcessGroupOptions& o) {
  return "process group (rank " + std::to_string(o.rank) + " of " + std::to_string(o.world_size) + ")";
}

// An environment variable as an int, or nullopt when unset.
std::optional<long> env_int(const char* name) {
  const char* text = std::getenv(name);
  if (!text) return std::nullopt;
  errno = 0;
  char* end = nullptr;
  const long value = std::strtol(text, &end, 10);
  if (*text == '\0' || *end != '\0' || errno != 0 || value < std::numeric_limits<int>::min() ||
      value > std::numeric_limits<int>::max()) {
    throw Error(std::string("environment: ") + name + "='" + text + "' is not an integer");
  }
  return value;
}

[[maybe_unused]] bool is_loopback(const std::string& host) {
  return host == "localhost" || host == "::1" || host.rfind("127.", 0) == 0;
}

void check(const ProcessGroupOptions& o) {
  if (o.world_size < 1) throw Error("process group: world size must be >= 1 (got " + std::to_string(o.world_size) + ")");
  if (o.rank < 0 || o.rank >= o.world_size) {
    throw Error("process group: rank " + std::to_string(o.rank) + " is outside 0.." + std::to_string(o.world_size - 1));
  }
  if (o.master_port < 1 || o.master_port > 65535) {
    throw Error("process group: port " + std::to_string(o.master_port) + " is outside 1..65535");
  }
  if (o.init_method != "env://" && o.init_method.rfind("file://", 0) != 0) {
    throw Error("process group: init method '" + o.init_method + "' is neither env:// nor file://PATH");
  }
  if (o.timeout.count() < 1) throw Error("process group: the timeout must be at least one second");
}

}  // namespace

// A process of the group that stopped (its own error, a kill) reaches the
// others as a closed connection within moments, not as a wait until the
// timeout: Gloo connects every pair at join. The closed socket is then not
// the cause, so the message sends the reader to the first error of the
// group's processes. Outside the Gloo block so that it is tested in every
// build.
std::string collective_failure_message(const ProcessGroupOptions& o, const std::string& what,
                                       const std::string& detail) {
  std::string message = where(o) + ": " + what + " failed: " + detail;
  // "Broken pipe": a write to a peer that has gone, now that SIGPIPE is ignored.
  if (detail.find("closed by peer") != std::string::npos || detail.find("reset by peer") != std::string::npos ||
      detail.find("Broken pipe") != std::string::npos) {
    message += " (another process of the group stopped: its own output says why)";
  }
  return message;
}

#if FUNPHASE_HAVE_GLOO

struct ProcessGroup::Impl {
  c10::intrusive_ptr<c10d::Store> store;
  c10::intrusive_ptr<c10d::ProcessGroupGloo> group;
};

bool process_groups_available() { return true; }

ProcessGroup::ProcessGroup(const ProcessGroupOptions& options) : options_(options), impl_(std::make_unique<Impl>()) {
  check(options_);
  // Gloo writes to its peers with writev, which raises SIGPIPE when a peer
  // has gone: without this a surviving process would die silently (exit
  // 141) instead of failing its collective with an error. Python ignores
  // SIGPIPE from the start, which is why torch.distributed never has to.
  std::signal(SIGPIPE, SIG_IGN);
  const auto timeout = std::chrono::duration_cast<std::chrono::milliseconds>(options_.timeout);
  try {
    if (options_.init_method.rfind("file://", 0) == 0) {
      impl_->store = c10::make_intrusive<c10d::FileStore>(options_.init_method.substr(7), options_.world_size);
    } else {
      c10d::TCPStoreOptions store;
      store.port = static_cast<std::uint16_t>(options_.master_port);
      // Under torchrun's agent the agent serves the store; else rank 0 does.
      store.isServer = !options_.agent_store && options_.rank == 0;
      store.numWorkers = static_cast<std::size_t>(options_.world_size);
      store.waitWorkers = true;
      store.timeout = timeout;
      store.multiTenant = true;
      impl_->store = c10::make_intrusive<c10d::TCPStore>(options_.master_addr, store);
      if (options_.agent_store) {
        impl_->store = c10::make_intrusive<c10d::PrefixStore>(
            "/worker/attempt_" + std::to_string(options_.restart_count), impl_->store);
      }
    }
    impl_->store->setTimeout(timeout);
    auto gloo = c10d::ProcessGroupGloo::Options::create(timeout);
    if (const char* name = std::getenv("GLOO_SOCKET_IFNAME"); name && *name) {
      gloo->devices.push_back(c10d::ProcessGroupGloo::createDeviceForInterface(name));
    } else if (options_.init_method != "env://" || is_loopback(options_.master_addr)) {
      gloo->devices.push_back(c10d::ProcessGroupGloo::createDeviceForHostname("127.0.0.1"));
    } else {
      gloo->devices.push_back(c10d::ProcessGroupGloo::createDefaultDevice());
    }
    // One thread: the processes are the parallelism, each core runs one.
    gloo->threads = 1;
    impl_->group =
        c10::make_intrusive<c10d::ProcessGroupGloo>(impl_->store, options_.rank, options_.world_size, gloo);
  } catch (const c10::Error& e) {
    throw Error(where(options_) + ": cannot join at " +
                (options_.init_method == "env://"
                     ? options_.master_addr + ":" + std::to_string(options_.master_port)
                     : options_.init_method) +
                ": " + e.what_without_backtrace());
  } catch (const std::exception& e) {
    throw Error(where(options_) + ": cannot join: " + e.what());
  }
}

namespace {

// Waits for a collective and turns whatever c10d or gloo throws (a peer gone,
// a timeout) into one funphase::Error naming the process and the operation.
void finish(const c10::intrusive_ptr<c10d::Work>& work, const ProcessGroupOptions& o, const char* what) {
  try {
    work->wait();
  } catch (const c10::Error& e) {
    throw Error(collective_failure_message(o, what, e.what_without_backtrace()));
  } catch (const std::exception& e) {
    throw Error(collective_failure_message(o, what, e.what()));
  }
}

template <class Call>
void collective(const ProcessGroupOptions& o, const char* what, Call call) {
  c10::intrusive_ptr<c10d::Work> work;
  try {
    work = call();
  } catch (const c10::Error& e) {
    throw Error(collective_failure_message(o, what, e.what_without_backtrace()));
  } catch (const std::exception& e) {
    throw Error(collective_failure_message(o, what, e.what()));
  }
  finish(work, o, what);
}

}  // namespace

void ProcessGroup::broadcast_from_primary(torch::nn::Module& module) {
  torch::NoGradGuard no_grad;
  std::vector<torch::Tensor> tensors;
  for (auto& p : module.parameters()) tensors.push_back(p.detach());
  for (auto& b : module.buffers()) tensors.push_back(b.detach());
  for (auto& t : tensors) {
    std::vector<at::Tensor> one{t};
    c10d::BroadcastOptions opts;
    opts.rootRank = 0;
    collective(options_, "broadcast of the weights", [&] { return impl_->group->broadcast(one, opts); });
  }
}

void ProcessGroup::average_gradients(const std::vector<torch::Tensor>& params) {
  if (options_.world_size == 1) return;
  torch::NoGradGuard no_grad;
  // Which parameters have a gradient on some process: the others keep none.
  std::vector<at::Tensor> defined{torch::zeros({static_cast<int64_t>(params.size())}, torch::kInt32)};
  for (size_t i = 0; i < params.size(); ++i)
    if (params[i].grad().defined()) defined[0][static_cast<int64_t>(i)] = 1;
  {
    c10d::AllreduceOptions opts;
    opts.reduceOp = c10d::ReduceOp::MAX;
    collective(options_, "all-reduce of the gradients' presence", [&] { return impl_->group->allreduce(defined, opts); });
  }
  // One flat buffer per (dtype, device): a few large messages instead of one
  // per parameter tensor.
  std::map<std::pair<int, std::string>, std::vector<torch::Tensor>> groups;
  const auto somewhere = defined[0].accessor<int32_t, 1>();
  for (size_t i = 0; i < params.size(); ++i) {
    const auto& p = params[i];
    if (somewhere[static_cast<int64_t>(i)] == 0) continue;  // no gradient anywhere
    if (!p.mutable_grad().defined()) p.mutable_grad() = torch::zeros_like(p);
    groups[{static_cast<int>(p.scalar_type()), p.device().str()}].push_back(p.mutable_grad());
  }
  for (auto& [key, grads] : groups) {
    std::vector<torch::Tensor> flat_parts;
    flat_parts.reserve(grads.size());
    for (const auto& g : grads) flat_parts.push_back(g.reshape({-1}));
    std::vector<at::Tensor> flat{torch::cat(flat_parts)};
    c10d::AllreduceOptions opts;
    opts.reduceOp = c10d::ReduceOp::SUM;
    collective(options_, "all-reduce of the gradients", [&] { return impl_->group->allreduce(flat, opts); });
    flat[0].div_(static_cast<double>(options_.world_size));
    int64_t offset = 0;
    for (auto& g : grads) {
      const int64_t n = g.numel();
      g.copy_(flat[0].narrow(0, offset, n).view_as(g));
      offset += n;
    }
  }
}

bool ProcessGroup::replicas_agree(torch::nn::Module& module) {
  torch::NoGradGuard no_grad;
  int32_t differ = 0;
  auto compare = [&](const torch::Tensor& t) {
    if (!t.is_floating_point() || t.numel() == 0) return;
    std::vector<at::Tensor> primary{t.detach().clone()};
    c10d::BroadcastOptions opts;
    opts.rootRank = 0;
    collective(options_, "broadcast of the weights for comparison", [&] { return impl_->group->broadcast(primary, opts); });
    // Exact equality (the driver checks the weights are finite first: NaN
    // never equals itself).
    if (!torch::equal(t.detach(), primary[0])) differ = 1;
  };
  for (const auto& p : module.parameters()) compare(p);
  for (const auto& b : module.buffers()) compare(b);
  std::vector<at::Tensor> flag{torch::full({1}, differ, torch::kInt32)};
  c10d::AllreduceOptions opts;
  opts.reduceOp = c10d::ReduceOp::MAX;
  collective(options_, "all-reduce of the comparison", [&] { return impl_->group->allreduce(flag, opts); });
  return flag[0].item<int32_t>() == 0;
}

namespace {

double reduce_one(c10d::ProcessGroupGloo& group, const ProcessGroupOptions& o, double value, c10d::ReduceOp op) {
  std::vector<at::Tensor> t{torch::full({1}, value, torch::kFloat64)};
  c10d::AllreduceOptions opts;
  opts.reduceOp = op;
  collective(o, "all-reduce of a number", [&] { return group.allreduce(t, opts); });
  return t[0].item<double>();
}

}  // namespace

double ProcessGroup::mean(double value) {
  return reduce_one(*impl_->group, options_, value, c10d::ReduceOp::SUM) / options_.world_size;
}
double ProcessGroup::min(double value) { return reduce_one(*impl_->group, options_, value, c10d::ReduceOp::MIN); }
double ProcessGroup::max(double value) { return reduce_one(*impl_->group, options_, value, c10d::ReduceOp::MAX); }

void ProcessGroup::barrier() {
  collective(options_, "barrier", [&] { return impl_->group->barrier(); });
}

#else  // built without c10d Gloo

struct ProcessGroup::Impl {};

bool process_groups_available() { return false; }

ProcessGroup::ProcessGroup(const ProcessGroupOptions& options) : options_(options) {
  check(options_);
  throw Error(where(options_) +
              ": this funphase was built without c10d's Gloo backend (docs/training.md, 'Many processes', says "
              "how to build with it)");
}

void ProcessGroup::broadcast_from_primary(torch::nn::Module&) {}
void ProcessGroup::average_gradients(const std::vector<torch::Tensor>&) {}
bool ProcessGroup::replicas_agree(torch::nn::Module&) { return true; }
double ProcessGroup::mean(double value) { return value; }
double ProcessGroup::min(double value) { return value; }
double ProcessGroup::max(double value) { return value; }
void ProcessGroup::barrier() {}

#endif

ProcessGroup::~ProcessGroup() = default;

void ProcessGroup::poison_gradients(const std::vector<torch::Tensor>& params) {
  torch::NoGradGuard no_grad;
  const double nan = std::numeric_limits<double>::quiet_NaN();
  for (const auto& p : params) {
    if (p.mutable_grad().defined()) p.mutable_grad().fill_(nan);
    else p.mutable_grad() = torch::full_like(p, nan);
  }
}

std::optional<ProcessGroupOptions> process_group_from_environment() {
  const auto world = env_int("WORLD_SIZE");
  if (!world) return std::nullopt;
  ProcessGroupOptions o;
  o.world_size = static_cast<int>(*world);
  if (o.world_size < 1) throw Error("environment: WORLD_SIZE=" + std::to_string(o.world_size) + " is below 1");
  const auto rank = env_int("RANK");
  if (!rank && o.world_size > 1) throw Error("environment: WORLD_SIZE is set but RANK is not");
  o.rank = static_cast<int>(rank.value_or(0));
  if (o.rank < 0 || o.rank >= o.world_size) {
    throw Error("environment: RANK=" + std::to_string(o.rank) + " is outside 0.." + std::to_string(o.world_size - 1) +
                " (WORLD_SIZE=" + std::to_string(o.world_size) + ")");
  }
  o.local_rank = static_cast<int>(env_int("LOCAL_RANK").value_or(o.rank));
  if (o.world_size > 1) {
    const char* addr = std::getenv("MASTER_ADDR");
    if (!addr || !*addr) throw Error("environment: WORLD_SIZE is " + std::to_string(o.world_size) + " but MASTER_ADDR is not set");
    o.master_addr = addr;
    const auto port = env_int("MASTER_PORT");
    if (!port) throw Error("environment: WORLD_SIZE is " + std::to_string(o.world_size) + " but MASTER_PORT is not set");
    if (*port < 1 || *port > 65535) throw Error("environment: MASTER_PORT=" + std::to_string(*port) + " is outside 1..65535");
    o.master_port = static_cast<int>(*port);
  }
  const char* agent = std::getenv("TORCHELASTIC_USE_AGENT_STORE");
  o.agent_store = agent && std::string(agent) == "True";
  o.restart_count = static_cast<int>(env_int("TORCHELASTIC_RESTART_COUNT").value_or(0));
  if (const auto seconds = env_int("FUNPHASE_PROCESS_GROUP_TIMEOUT")) o.timeout = std::chrono::seconds(*seconds);
  check(o);
  return o;
}

namespace {
std::shared_ptr<ProcessGroup>& default_group_slot() {
  static std::shared_ptr<ProcessGroup> group;
  return group;
}
}  // namespace

std::shared_ptr<ProcessGroup> default_process_group() { return default_group_slot(); }
void set_default_process_group(std::shared_ptr<ProcessGroup> group) { default_group_slot() = std::move(group); }

}  // namespace funphase
