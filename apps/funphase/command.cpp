#include "command.h"

#include <algorithm>

namespace funphase::cli {

namespace {
std::vector<CommandInfo>& registry() {
  static std::vector<CommandInfo> commands;
  return commands;
}
}  // namespace

bool register_command(CommandInfo info) {
  auto& commands = registry();
  commands.push_back(std::move(info));
  std::stable_sort(commands.begin(), commands.end(),
                   [](const CommandInfo& a, const CommandInfo& b) { return a.order < b.order; });
  return true;
}

const std::vector<CommandInfo>& registered_commands() { return registry(); }

}  // namespace funphase::cli
