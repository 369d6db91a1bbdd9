// Running the Debian tools the plots and videos are made with (gnuplot,
// ffmpeg) as child processes: no shell, so paths need no quoting, and a
// failure becomes one funphase::Error line naming the tool and its message.
#pragma once

#include <filesystem>
#include <functional>
#include <string>
#include <vector>

namespace funphase::viz {

// Full path of `program` found on PATH, or "" when it is not installed.
std::filesystem::path find_program(const std::string& program);

// Runs argv[0] (looked up on PATH) with its arguments. `feed`, when given, is
// called with a writer for the child's stdin (returns false once the child
// stopped reading, e.g. it died). The child's stderr is collected. Throws
// funphase::Error "<what>: <tool> failed (exit N): <first line of its stderr>"
// when it cannot start or exits non-zero, and "<what>: <tool> not found ..."
// naming the Debian package `package` when it is not installed.
void run_program(const std::vector<std::string>& argv, const std::string& what, const std::string& package,
                 const std::function<void(const std::function<bool(const void*, size_t)>&)>& feed = {});

}  // namespace funphase::viz
