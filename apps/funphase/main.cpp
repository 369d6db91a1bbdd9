// funphase: the command-line tool. Subcommands live in cmd_*.cpp.
#include <signal.h>
#include <sys/prctl.h>
#include <unistd.h>

#include <cstdlib>
#include <iostream>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "command.h"
#include "funphase/core/error.h"
#include "funphase/runtime/process_group.h"
#include "funphase/runtime/runtime.h"
#include "funphase/runtime/torch_compat.h"
#include "funphase/io/bvh.h"
#include "launch.h"

namespace {

// Data-parallel training (runtime/process_group.h): `--nproc N` on this
// machine starts N ranks and waits for them (returns their code); under
// torchrun (WORLD_SIZE > 1) this process joins its group. Only commands that
// train data-parallel accept either. Returns -1 when this process goes on to
// run the command.
// "train, train-diffusion and ...": the commands that train data-parallel.
std::string data_parallel_commands() {
  std::vector<std::string> names;
  for (const auto& c : funphase::cli::registered_commands())
    if (c.data_parallel) names.push_back(c.name);
  std::string out;
  for (size_t i = 0; i < names.size(); ++i) out += (i == 0 ? "" : i + 1 == names.size() ? " and " : ", ") + names[i];
  return out;
}

int start_process_group(const funphase::cli::CommandInfo& command, int nproc, char** argv) {
  using namespace funphase;
  const char* world = std::getenv("WORLD_SIZE");
  const bool world_above_one = world && std::string(world) != "1" && std::string(world) != "0";
  if ((nproc > 1 || world_above_one) && !command.data_parallel) {
    throw Error("funphase " + command.name + " does not train data-parallel: --nproc and torchrun's WORLD_SIZE apply "
                "to " + data_parallel_commands());
  }
  if (!command.data_parallel) return -1;
  const auto env = process_group_from_environment();
  const bool in_group = env && env->world_size > 1;
  // The launcher marks the ranks it starts, which see the same --nproc.
  const char* launched = std::getenv("FUNPHASE_LAUNCHED_NPROC");
  const bool started_by_launcher = launched && std::to_string(nproc) == launched;
  if (launched && !in_group) {
    throw Error("FUNPHASE_LAUNCHED_NPROC is set without a group (WORLD_SIZE): only funphase --nproc sets it");
  }
  if (nproc > 1 && env && !started_by_launcher) {
    throw Error("--nproc " + std::to_string(nproc) + " inside a process group (WORLD_SIZE is set): the launcher "
                "already started the ranks");
  }
  if (nproc > 1 && !started_by_launcher) {
    if (!process_groups_available()) {
      throw Error("--nproc: this funphase was built without c10d's Gloo backend (docs/training.md, "
                  "'Many processes', says how to build with it)");
    }
    return cli::launch_local_group(nproc, argv);
  }
  if (started_by_launcher) {
    // A rank of `funphase --nproc` ends with its launcher, even one killed
    // with SIGKILL, instead of waiting alone for the timeout.
    ::prctl(PR_SET_PDEATHSIG, SIGTERM);
    const char* launcher = std::getenv("FUNPHASE_LAUNCHER_PID");
    if (launcher && std::to_string(::getppid()) != launcher) return 1;  // it is gone already
  }
  if (in_group) set_default_process_group(std::make_shared<ProcessGroup>(*env));
  return -1;
}

// "rank N: " in a process of a data-parallel group (every rank reports its
// own failure), "" otherwise.
std::string rank_prefix() {
  const char* world = std::getenv("WORLD_SIZE");
  const char* rank = std::getenv("RANK");
  if (!world || !rank || std::string(world) == "1") return "";
  return std::string("rank ") + rank + ": ";
}

}  // namespace

int main(int argc, char** argv) {
  using namespace funphase;
  CLI::App app{"funphase: periodic functional autoencoder for skeletal motion"};
  app.require_subcommand(1);
  app.set_version_flag("--version", std::string("funphase 0.1.0 (LibTorch ") + compat::torch_version() + ")");
  // One thread by default: the fastest measured for the small and tiny
  // presets (two threads make a small training step 2.6x slower on 2 cores);
  // the paper preset gains 1.24x from two (docs/training.md).
  int threads = 1;
  app.add_option("--threads", threads, "CPU threads for torch (0 = one per core; more pay off only for large models)")
      ->check(CLI::Range(0, 4096))
      ->capture_default_str();
  // Caps on what one BVH file may ask for (io::BvhLimits); real motion capture
  // is far below them, a corrupt or hostile header is not.
  io::BvhLimits bvh_limits = io::default_bvh_limits();
  auto add_limit = [&app](const char* flag, auto& value, const char* help) {
    app.add_option(flag, value, help)->check(CLI::PositiveNumber)->capture_default_str();
  };
  add_limit("--bvh-max-frames", bvh_limits.max_frames, "largest frame count a BVH file may declare");
  add_limit("--bvh-max-joints", bvh_limits.max_joints, "most joints a BVH file may declare");
  add_limit("--bvh-max-joint-frames", bvh_limits.max_joint_frames,
            "largest frames x joints of a BVH file (what its clip costs in memory)");
  add_limit("--bvh-max-values", bvh_limits.max_values, "largest frames x channels of a BVH file");
  add_limit("--bvh-max-frame-time", bvh_limits.max_frame_time, "longest Frame Time of a BVH file (seconds)");

  // Data-parallel training: how many processes train together on this
  // machine (each with --threads threads).
  int nproc = 1;
  app.add_option("--nproc", nproc,
                 "processes that train together on this machine, data-parallel over c10d (" +
                     data_parallel_commands() + "); torchrun starts them across machines")
      ->check(CLI::Range(1, 1024))
      ->capture_default_str();

  std::function<int()> action;
  const cli::CommandInfo* chosen = nullptr;
  for (const auto& command : cli::registered_commands()) {
    CLI::App* sub = app.add_subcommand(command.name, command.description);
    auto run = command.setup(*sub);
    sub->final_callback([&action, &chosen, &command, run] {
      action = run;
      chosen = &command;
    });
  }
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    // --help and --version end here with code 0; a bad command line is
    // reported like every other error: one line, exit code 1.
    if (e.get_exit_code() == static_cast<int>(CLI::ExitCodes::Success)) return app.exit(e);
    std::cerr << "funphase: error: " << e.what() << " (see --help)\n";
    return 1;
  }
  try {
    if (chosen) {
      const int launched = start_process_group(*chosen, nproc, argv);
      if (launched >= 0) return launched;
    }
    configure_threads(threads);
    io::set_default_bvh_limits(bvh_limits);
    return action ? action() : 0;
  } catch (const funphase::Error& e) {
    std::cerr << "funphase: error: " << rank_prefix() << e.what() << "\n";
    return 1;
  } catch (const c10::Error& e) {
    std::cerr << "funphase: error: " << rank_prefix() << e.what_without_backtrace() << "\n";
    return 1;
  } catch (const std::exception& e) {
    std::cerr << "funphase: error: " << rank_prefix() << e.what() << "\n";
    return 1;
  }
}
