"""Plays torchrun's elastic agent for `funphase train` ranks (the test of its env:// path).

torchrun's agent serves the c10d TCPStore on MASTER_PORT itself and starts every worker with
TORCHELASTIC_USE_AGENT_STORE=True, so no worker may serve it. Debian's torchrun (1.13) cannot run
on Python 3.11 (an enum check in its redirect handling), so this script does what the agent does:
a TCPStore server on a free port (the same LibTorch as funphase's), N workers with torchrun's
variables, their exit codes. Exit 77 (skipped) where this Python has no torch.

    torchrun_agent.py N COMMAND...
"""
import os
import subprocess
import sys
from datetime import timedelta

try:
    import torch.distributed as dist
except ImportError:
    print("torchrun_agent: this Python has no torch.distributed; skipped")
    sys.exit(77)

n, cmd = int(sys.argv[1]), sys.argv[2:]
store = dist.TCPStore("127.0.0.1", 0, n, True, timedelta(seconds=120), wait_for_workers=False)
procs = []
for rank in range(n):
    env = dict(os.environ, RANK=str(rank), LOCAL_RANK=str(rank), WORLD_SIZE=str(n), LOCAL_WORLD_SIZE=str(n),
               MASTER_ADDR="127.0.0.1", MASTER_PORT=str(store.port), TORCHELASTIC_USE_AGENT_STORE="True",
               TORCHELASTIC_RESTART_COUNT="0", FUNPHASE_PROCESS_GROUP_TIMEOUT="120")
    procs.append(subprocess.Popen(cmd, env=env))
codes = [p.wait() for p in procs]
print("torchrun_agent: exit codes", codes)
sys.exit(0 if all(c == 0 for c in codes) else 1)
