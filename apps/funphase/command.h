// The subcommand registry of the funphase tool. Each cmd_<name>.cpp defines
// one subcommand and registers it with a static FUNPHASE_COMMAND block; the
// options of a command live in one struct inside its own file, all of it in
// namespace funphase::cli::cmd_<name> (the unity build compiles several
// command files as one translation unit, so their names must not meet).
#pragma once

#include <functional>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

namespace funphase::cli {

// Adds the command's options to `sub` and returns the action to run once the
// command line parsed. The action returns the process exit code. It may throw
// funphase::Error, which main() prints as one line and turns into exit 1.
using CommandSetup = std::function<std::function<int()>(CLI::App& sub)>;

struct CommandInfo {
  std::string name;
  std::string description;
  int order;  // position in --help
  CommandSetup setup;
  // Whether the command trains data-parallel in a process group
  // (`funphase --nproc N`, or under torchrun); the others refuse to.
  bool data_parallel = false;
};

bool register_command(CommandInfo info);
const std::vector<CommandInfo>& registered_commands();

}  // namespace funphase::cli

#define FUNPHASE_CONCAT_INNER(a, b) a##b
#define FUNPHASE_CONCAT(a, b) FUNPHASE_CONCAT_INNER(a, b)
// Usage: FUNPHASE_COMMAND("info", "Describe a BVH file or folder", 10, setup_fn);
#define FUNPHASE_COMMAND(name, description, order, setup) \
  static const bool FUNPHASE_CONCAT(funphase_command_registered_, __LINE__) = \
      ::funphase::cli::register_command({name, description, order, setup})
// The same for a command that trains data-parallel (CommandInfo::data_parallel).
#define FUNPHASE_DATA_PARALLEL_COMMAND(name, description, order, setup) \
  static const bool FUNPHASE_CONCAT(funphase_command_registered_, __LINE__) = \
      ::funphase::cli::register_command({name, description, order, setup, true})
