// `funphase --nproc N COMMAND ...`: data-parallel training on this machine
// without torchrun. The launcher starts N copies of its own command line as
// the ranks of one c10d process group (torchrun's variables RANK,
// LOCAL_RANK, WORLD_SIZE, LOCAL_WORLD_SIZE, MASTER_ADDR=127.0.0.1 and a free
// MASTER_PORT in their environment, and FUNPHASE_LAUNCHED_NPROC=N, which
// tells a rank that its own --nproc N is the launcher's), waits for them, and when one fails stops
// the others (SIGTERM, SIGKILL after 20 s), so that a failure never leaves the
// rest waiting for it. Each rank also stops if the launcher dies
// (PR_SET_PDEATHSIG, set by main() from FUNPHASE_LAUNCHER_PID).
#pragma once

namespace funphase::cli {

// Runs the group and returns the exit code for the launcher: 0 when every
// rank exited 0, else the first failing rank's code (128 + signal for a rank
// killed by a signal). SIGINT and SIGTERM sent to the launcher are passed on.
// Throws funphase::Error when a process cannot be started.
int launch_local_group(int nproc, char** argv);

}  // namespace funphase::cli
