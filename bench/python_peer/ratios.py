#!/usr/bin/env python3
"""Prints C++ / Python ratios from one `make bench` run: bench_nn's Google
Benchmark JSON beside bench_peer.py's JSON (the same work at the same sizes).

    ratios.py BENCH_NN.json PEER.json
"""
import json
import sys

# bench_nn benchmark (run name without /real_time) -> bench_peer name, and what it is.
PAIRS = [
    ("BM_TrainStepFullLoss/0/1/min_time:3.000", "train_step/small/1", "small train step, 16 x 60 x 21, 1 thread"),
    ("BM_TrainStepFullLoss/0/2/min_time:3.000", "train_step/small/2", "small train step, 16 x 60 x 21, 2 threads"),
    ("BM_TrainStepFullLoss/1/2/iterations:3", "train_step/paper/2", "paper train step, 32 x 60 x 23, 2 threads"),
    ("BM_SmallEncodeOneWindow/1", "encode/1", "small batch-1 encode, 1 thread"),
    ("BM_SmallDecodeOneWindow/1", "decode/1", "small batch-1 decode (60 x 21 queries), 1 thread"),
    ("BM_SmallEncodeOneWindow/2", "encode/2", "small batch-1 encode, 2 threads"),
    ("BM_SmallDecodeOneWindow/2", "decode/2", "small batch-1 decode, 2 threads"),
]
UNIT = {"ns": 1e-6, "us": 1e-3, "ms": 1.0, "s": 1e3}


def main(cpp_path, peer_path):
    with open(cpp_path) as f:
        cpp = {b["run_name"]: b["real_time"] * UNIT[b["time_unit"]] for b in json.load(f)["benchmarks"]
               if b.get("run_type", "iteration") == "iteration"}
    with open(peer_path) as f:
        peer = json.load(f)
    print("C++ (funphase) against the Python peer (torch %s), same machine, same run:" % peer["torch"])
    print("| work | funphase ms | Python ms | Python / funphase |")
    print("|---|---:|---:|---:|")
    for cpp_name, peer_name, what in PAIRS:
        ours = cpp.get(cpp_name + "/real_time")
        theirs = peer["results"].get(peer_name, {}).get("seconds")
        if ours is None or theirs is None:
            continue
        theirs *= 1e3
        print("| %s | %.2f | %.2f | %.2fx |" % (what, ours, theirs, theirs / ours))
    return 0


if __name__ == "__main__":
    if len(sys.argv) != 3:
        print(__doc__)
        sys.exit(2)
    sys.exit(main(sys.argv[1], sys.argv[2]))
