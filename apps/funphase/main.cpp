// funphase: the command-line tool. Subcommands live in cmd_*.cpp.
#include <iostream>

#include <CLI/CLI.hpp>

#include "command.h"
#include "funphase/core/error.h"
#include "funphase/runtime/runtime.h"
#include "funphase/runtime/torch_compat.h"
#include "funphase/io/bvh.h"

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

  std::function<int()> action;
  for (const auto& command : cli::registered_commands()) {
    CLI::App* sub = app.add_subcommand(command.name, command.description);
    auto run = command.setup(*sub);
    sub->final_callback([&action, run] { action = run; });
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
    configure_threads(threads);
    io::set_default_bvh_limits(bvh_limits);
    return action ? action() : 0;
  } catch (const funphase::Error& e) {
    std::cerr << "funphase: error: " << e.what() << "\n";
    return 1;
  } catch (const c10::Error& e) {
    std::cerr << "funphase: error: " << e.what_without_backtrace() << "\n";
    return 1;
  } catch (const std::exception& e) {
    std::cerr << "funphase: error: " << e.what() << "\n";
    return 1;
  }
}
