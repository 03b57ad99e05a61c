"""A default step against the machine's memory bandwidth.

What it measures and prints:

1. the STREAM triad ``a[i] = b[i] + s * c[i]`` in numba on three arrays of
   ``--mib`` MiB each, the best of ``--repeat`` (``time.perf_counter``):
   the bandwidth as STREAM counts it, 24 bytes an element (the
   write-allocate read of ``a`` would add 8 more);
2. the default 2D dam break at ``--nx`` (``gsph -gsph_case dam_break
   -gsph_dam_break_nx NX -ts_max_steps STEPS``, one warm-up run first):
   its time a step, the difference of the ``wall_seconds`` of runs of
   STEPS and 2 STEPS steps over STEPS (the set-up and output cancel);
3. a floor on the bytes that step moves: the particles' pairs (fluid
   particles closer than 2h at the last frame, each ordered pair) carry
   the shape functions' CSR, ``4 + 8 + 8 dim`` bytes a pair (column index,
   N, grad N), written once by the nodal pass and read once by the rates;
   the neighbour search writes the index once more.  Every other array
   (positions, fields, wall pairs, the stabilisers' pass) is left out, so
   the true traffic is larger: the ratio printed, step time over floor
   time, is an upper bound on how far the step is from the memory limit.

Run: ``python benchmarks/bench_memory.py [--nx 60] [--steps 300]``.
"""
from __future__ import annotations

import argparse
import glob
import json
import os
import subprocess
import sys
import tempfile
import time

import h5py
import numba
import numpy as np


@numba.njit(cache=True)
def triad(a, b, c, s):
    for i in range(a.shape[0]):
        a[i] = b[i] + s * c[i]


def stream_bandwidth(mib: int, repeat: int) -> float:
    """Bytes a second of the triad, STREAM's count (24 B an element)."""
    n = mib * 2 ** 20 // 8
    a, b, c = np.zeros(n), np.ones(n), np.full(n, 2.0)
    triad(a, b, c, 3.0)
    best = np.inf
    for _ in range(repeat):
        t0 = time.perf_counter()
        triad(a, b, c, 3.0)
        best = min(best, time.perf_counter() - t0)
    return 24.0 * n / best


def dam_break_step(nx: int, steps: int, work: str) -> tuple[float, dict, str]:
    """Seconds a step of the default dam break, the longer run's summary
    and output directory."""
    gsph = os.path.join(os.path.dirname(sys.executable), "gsph")

    def run(n, name):
        out = os.path.join(work, name)
        subprocess.run([gsph, "-gsph_case", "dam_break", "-gsph_dam_break_nx", str(nx),
                        "-ts_max_steps", str(n), "-gsph_monitor_every", "-1", "-gsph_png",
                        "0", "-gsph_output_dir", out], check=True, capture_output=True)
        with open(os.path.join(out, "summary.json")) as f:
            return json.load(f), out

    run(steps, "warm")
    short, _ = run(steps, "short")
    long_, out = run(2 * steps, "long")
    return (long_["wall_seconds"] - short["wall_seconds"]) / steps, long_, out


def fluid_pairs(out: str, h: float) -> int:
    """Ordered pairs of fluid particles closer than 2h at the last frame."""
    from scipy.spatial import cKDTree
    last = sorted(glob.glob(os.path.join(out, "particles_*.h5")))[-1]
    with h5py.File(last) as f:
        x = f["position"][()][f["kind"][()].ravel() == 0]
    return int(cKDTree(x).query_pairs(2 * h, output_type="ndarray").shape[0] * 2 + len(x))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--mib", type=int, default=256, help="MiB an array (default %(default)s)")
    ap.add_argument("--repeat", type=int, default=10)
    ap.add_argument("--nx", type=int, default=60)
    ap.add_argument("--steps", type=int, default=300)
    a = ap.parse_args(argv)
    bw = stream_bandwidth(a.mib, a.repeat)
    print(f"STREAM triad, 3 x {a.mib} MiB, best of {a.repeat}: {bw / 1e9:.2f} GB/s")
    with tempfile.TemporaryDirectory(prefix="gsph-bench-memory-") as work:
        dt_step, s, out = dam_break_step(a.nx, a.steps, work)
        pairs = fluid_pairs(out, s["h"])
    dim = s["dim"]
    per_pair = 2 * (4 + 8 + 8 * dim) + 4
    floor = pairs * per_pair
    n = s["n_fluid"] + s["n_wall"]
    print(f"dam break nx {a.nx}: {s['n_fluid']} fluid + {s['n_wall']} wall particles, "
          f"steps {a.steps} to {2 * a.steps}: {dt_step * 1e3:.3f} ms a step ({dt_step / n * 1e9:.0f} ns a "
          f"particle)")
    print(f"floor: {pairs} fluid pairs x {per_pair} B = {floor / 1e6:.2f} MB a step "
          f"({floor / s['n_fluid']:.0f} B a fluid particle), {floor / bw * 1e3:.3f} ms at "
          f"the triad's bandwidth")
    print(f"step time / floor time: {dt_step / (floor / bw):.1f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
