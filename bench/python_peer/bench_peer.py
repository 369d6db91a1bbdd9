#!/usr/bin/env python3
"""Times the Python peer on the work bench/bench_nn.cpp times in C++, at the
same sizes, so scripts/bench.sh can print C++ / Python ratios from one run:

  train_step/<preset>/<threads>  encode, decode every frame and joint, the full
                                 loss, backward, clip, AdamW (BM_TrainStepFullLoss)
  encode/<threads>, decode/<threads>  one 60-frame, 21-joint window of the small
                                 preset, no grad (BM_SmallEncodeOneWindow,
                                 BM_SmallDecodeOneWindow)

    bench_peer.py OUT.json [--quick]

Writes {name: {"seconds": median wall time per step, "params": N}} and prints
the same. Run it under the allocator the C++ side uses (scripts/bench.sh
preloads jemalloc with the same options). Exit 77 where there is no torch.
"""
import json
import os
import statistics
import sys
import time

try:
    import torch
except ImportError:
    print("bench_peer: skipped: this Python (%s) has no torch; on Debian: apt install python3-torch" % sys.executable)
    sys.exit(77)

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import funphase_peer as peer  # noqa: E402

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
FRAMES = 60


def preset(name):
    with open(os.path.join(ROOT, "configs", name + ".json")) as f:
        return json.load(f)


def tree_parents(joints):
    return [-1] + [(j - 1) // 2 for j in range(1, joints)]


def laplacian_codes(parents, dim):
    """Normalised-Laplacian eigenvectors as joint codes. Timing only: any
    [J, dim] tensor costs the network the same."""
    j = len(parents)
    a = torch.zeros(j, j, dtype=torch.float64)
    for c, p in enumerate(parents[1:], 1):
        a[c, p] = a[p, c] = 1
    d = a.sum(1).rsqrt()
    lap = torch.eye(j, dtype=torch.float64) - d[:, None] * a * d[None, :]
    vecs = torch.linalg.eigh(lap)[1][:, 1:dim + 1]
    return torch.nn.functional.pad(vecs, (0, max(0, dim - vecs.shape[1]))).float()


def make_input(config, batch, joints):
    torch.manual_seed(0)
    parents = tree_parents(joints)
    rot6d = torch.randn(batch, FRAMES, joints, 6)
    root = torch.randn(batch, FRAMES, 3)
    times = (torch.arange(FRAMES, dtype=torch.float32) / 60.0).expand(batch, FRAMES).contiguous()
    codes = laplacian_codes(parents, config["joint_code_dim"]).expand(batch, joints, -1).contiguous()
    mask = torch.ones(batch, joints, dtype=torch.bool)
    return parents, rot6d, root, times, codes, mask


def median_time(step, iterations, warmup=1):
    for _ in range(warmup):
        step()
    times = []
    for _ in range(iterations):
        start = time.perf_counter()
        step()
        times.append(time.perf_counter() - start)
    return statistics.median(times)


def train_step(name, batch, joints, iterations):
    config = preset(name)
    model = peer.FunPhase(config)
    parents, rot6d, root, times, codes, mask = make_input(config, batch, joints)
    offsets = torch.randn(batch, joints, 3) * 10.0
    root_mean, root_std = torch.zeros(3), torch.full((3,), 30.0)
    with torch.no_grad():
        targets = peer.forward_kinematics(peer.sixd_to_matrix(rot6d), root * root_std, offsets.unsqueeze(1), parents)
    query_joints = torch.arange(joints)
    weights = {"rotation": 0.5, "root": 0.5, "fk": 50.0, "foot": 0.005, "velocity": 0.0}
    optimizer = torch.optim.AdamW(model.parameters(), lr=1e-4, weight_decay=0.0)

    def step():
        optimizer.zero_grad()
        _, _, latent = model.encode(rot6d, root, times, codes, mask)
        pred_rot6d, pred_root = model.decode(latent, times, codes)
        loss = peer.funphase_loss(pred_rot6d, pred_root, rot6d, root, targets, query_joints, times, mask, offsets,
                                  root_mean, root_std, parents, [joints - 2, joints - 1], weights)["total"]
        loss.backward()
        torch.nn.utils.clip_grad_norm_(model.parameters(), 1.0)
        optimizer.step()
        loss.item()

    return median_time(step, iterations), sum(p.numel() for p in model.parameters())


def inference(kind, iterations):
    config = preset("small")
    model = peer.FunPhase(config).eval()
    _, rot6d, root, times, codes, mask = make_input(config, 1, 21)
    with torch.no_grad():
        latent = model.encode(rot6d, root, times, codes, mask)[2]

        def encode():
            model.encode(rot6d, root, times, codes, mask)

        def decode():
            model.decode(latent, times, codes)

        return median_time(encode if kind == "encode" else decode, iterations, warmup=5), \
            sum(p.numel() for p in model.parameters())


def set_threads(threads):
    """torch's intra-op threads and OpenBLAS's, as funphase's --threads sets both."""
    torch.set_num_threads(threads)
    import ctypes
    with open("/proc/self/maps") as maps:  # the OpenBLAS torch loaded (privately, so not by symbol lookup)
        paths = {line.split()[-1] for line in maps if "openblas" in line and ".so" in line.split()[-1]}
    for path in paths:
        try:
            ctypes.CDLL(path).openblas_set_num_threads(threads)
        except (OSError, AttributeError):
            pass  # another BLAS: OPENBLAS_NUM_THREADS from the caller holds


def main(out_path, quick):
    results = {}
    for threads in (1, 2):
        set_threads(threads)
        for kind in ("encode", "decode"):
            seconds, params = inference(kind, 50 if quick else 200)
            results["%s/%d" % (kind, threads)] = {"seconds": seconds, "params": params}
        seconds, params = train_step("small", 16, 21, 5 if quick else 20)
        results["train_step/small/%d" % threads] = {"seconds": seconds, "params": params}
    if not quick:
        set_threads(2)
        seconds, params = train_step("paper", 32, 23, 2)
        results["train_step/paper/2"] = {"seconds": seconds, "params": params}
    for name, r in results.items():
        print("bench_peer: %-22s %10.3f ms  (%d parameters, torch %s)" % (name, r["seconds"] * 1e3, r["params"],
                                                                         torch.__version__))
    with open(out_path, "w") as f:
        json.dump({"torch": torch.__version__, "results": results}, f, indent=1)
    return 0


if __name__ == "__main__":
    args = [a for a in sys.argv[1:] if a != "--quick"]
    if len(args) != 1:
        print(__doc__)
        sys.exit(2)
    sys.exit(main(args[0], "--quick" in sys.argv))
