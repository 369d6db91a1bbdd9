#!/usr/bin/env python3
"""The synthetic-gait known answers of the phase manifold (docs/fidelity.md).

  phase_rate.py PHASES.json STRIDE_HZ

PHASES.json is what `funphase encode` writes with the per-frame manifold
(FunPhase "funphase-phases" or DeepPhase "deepphase-phases"); STRIDE_HZ is the
clip's true gait frequency (`funphase synth` prints it, synthetic clips carry
it as the stride_hz label). Per channel it prints the mean amplitude, the mean
FFT-layer frequency (DeepPhase: Hz; FunPhase: cycles per latent period, which
is no time unit), and from the manifold (a sin 2 pi s, a cos 2 pi s) of each
frame the rate at which the phase turns (Hz, a least-squares slope of the
unwrapped angle) and how constant the radius is (coefficient of variation).
A channel that follows the gait turns at STRIDE_HZ with a nearly constant
radius: a closed cycle. The first and last quarter of the frames are left out
(their windows repeat edge frames).

Standard library only, so it runs on any Python 3.
"""
import json
import math
import statistics
import sys


def unwrap(angles):
    out = [angles[0]]
    for a in angles[1:]:
        d = (a - out[-1] + math.pi) % (2 * math.pi) - math.pi
        out.append(out[-1] + d)
    return out


def slope(xs, ys):
    mx, my = statistics.mean(xs), statistics.mean(ys)
    return sum((x - mx) * (y - my) for x, y in zip(xs, ys)) / sum((x - mx) ** 2 for x in xs)


def per_frame_parameters(j):
    """amplitude and frequency per frame [T][C] (FunPhase: of the window a frame lies in)."""
    if j.get("format") == "deepphase-phases":
        return j["amplitude"], j["frequency"]
    if j.get("format") == "funphase-phases":
        frames, width = j["frames"], j["window_frames"]
        amp, freq = [None] * frames, [None] * frames
        for w in j["windows"]:
            for t in range(w["start_frame"], min(frames, w["start_frame"] + width)):
                amp[t], freq[t] = w["amplitude"], w["frequency"]
        return amp, freq
    raise SystemExit(f"{sys.argv[1]}: not a phases file (format {j.get('format')!r})")


def main():
    if len(sys.argv) != 3:
        raise SystemExit(__doc__)
    path, truth = sys.argv[1], float(sys.argv[2])
    with open(path) as f:
        j = json.load(f)
    if "manifold" not in j:
        raise SystemExit(f"{path}: no per-frame manifold (encode without --no-manifold)")
    manifold, fps = j["manifold"], j["fps"]
    amp, freq = per_frame_parameters(j)
    frames, channels = len(manifold), len(manifold[0]) // 2
    lo, hi = frames // 4, frames - frames // 4
    if hi - lo < 4:
        raise SystemExit(f"{path}: {frames} frames are too few")
    times = [t / fps for t in range(lo, hi)]
    print(f"{path}: {frames} frames at {fps:g} fps, {channels} channels, stride frequency {truth:g} Hz")
    print("channel  amplitude  fft frequency  phase turns (Hz)  turns / stride  radius cv")
    rows = []
    for c in range(channels):
        x = [manifold[t][2 * c] for t in range(lo, hi)]
        y = [manifold[t][2 * c + 1] for t in range(lo, hi)]
        turns = abs(slope(times, unwrap([math.atan2(a, b) for a, b in zip(x, y)]))) / (2 * math.pi)
        radius = [math.hypot(a, b) for a, b in zip(x, y)]
        cv = statistics.pstdev(radius) / statistics.mean(radius)
        a = statistics.mean(amp[t][c] for t in range(lo, hi))
        f = statistics.mean(freq[t][c] for t in range(lo, hi))
        rows.append((a, c))
        print(f"{c:7d}  {a:9.3f}  {f:13.3f}  {turns:16.3f}  {turns / truth:14.3f}  {cv:9.3f}")
    strongest = max(rows)[1]
    print(f"strongest channel: {strongest}")


if __name__ == "__main__":
    main()
