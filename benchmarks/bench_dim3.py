"""The 3D building blocks against the 2D ones, per neighbour pair.

What it measures: the serial wall time (``time.perf_counter``, the best of
``--repeat`` calls after one warm-up, so compilation is excluded) of the
neighbour search of the particles among themselves and of their linear
MLS shape functions (cubic spline, RKPM weights, with gradients and with
the values alone), on a jittered lattice of spacing dx with h = 1.3 dx:
200 x 200 particles in 2D, 34^3 in 3D (about 40 000 each, 21 and 71
neighbours a particle); in 2D also the fused nodal pass.  Printed: the
pairs, milliseconds per call and nanoseconds per pair.

Run: ``python benchmarks/bench_dim3.py [--repeat 7]``.  On a shared
machine repeat the whole script a few times and compare the 2D and 3D
lines of one run only.
"""
from __future__ import annotations

import argparse
import time

import numpy as np

from gsph.generated.nodal2 import nodal_pass
from gsph.kernels import KERNELS
from gsph.neighbors import neighbor_lists
from gsph.shape import shape_functions

DX = 0.01
H = 1.3 * DX
CUBIC = KERNELS["cubic"]


def jittered_lattice(n, dim, seed=0):
    g = np.arange(n) * DX + DX / 2
    x = np.stack(np.meshgrid(*[g] * dim, indexing="ij"), -1).reshape(-1, dim)
    return x + 0.2 * DX * np.random.default_rng(seed).uniform(-1, 1, x.shape)


def best(f, repeat):
    f()
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        f()
        times.append(time.perf_counter() - t0)
    return min(times)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--repeat", type=int, default=7)
    repeat = ap.parse_args().repeat
    x2 = jittered_lattice(200, 2)
    x3 = jittered_lattice(34, 3)
    v2 = np.full(len(x2), DX ** 2)
    v3 = np.full(len(x3), DX ** 3)
    ip2, ind2 = neighbor_lists(x2, x2, 2 * H)
    ip3, ind3 = neighbor_lists(x3, x3, 2 * H)
    n = len(x2)
    rho = np.full(n, 1000.0)
    rows = [
        ("2D neighbor_lists", len(ind2), lambda: neighbor_lists(x2, x2, 2 * H)),
        ("2D shape_functions", len(ind2),
         lambda: shape_functions(x2, x2, v2, ip2, ind2, H, CUBIC, "mls", "rkpm")),
        ("2D   values alone", len(ind2),
         lambda: shape_functions(x2, x2, v2, ip2, ind2, H, CUBIC, "mls", "rkpm",
                                 gradients=False)),
        ("2D nodal_pass", len(ind2),
         lambda: nodal_pass(x2, v2, ip2, ind2, H, CUBIC, "mls", "rkpm", 1e6,
                            np.zeros((n, 2)), rho, rho, np.full(n, 1e5), 7.0,
                            np.full(n, 1e-3), (0.0, -9.81))),
        ("3D neighbor_lists", len(ind3), lambda: neighbor_lists(x3, x3, 2 * H)),
        ("3D shape_functions", len(ind3),
         lambda: shape_functions(x3, x3, v3, ip3, ind3, H, CUBIC, "mls", "rkpm")),
        ("3D   values alone", len(ind3),
         lambda: shape_functions(x3, x3, v3, ip3, ind3, H, CUBIC, "mls", "rkpm",
                                 gradients=False)),
    ]
    print(f"2D: {len(x2)} particles, 3D: {len(x3)} particles")
    print(f"{'call':22s} {'pairs':>9s} {'ms':>9s} {'ns/pair':>8s}")
    for name, pairs, f in rows:
        t = best(f, repeat)
        print(f"{name:22s} {pairs:9d} {t * 1e3:9.2f} {t / pairs * 1e9:8.1f}")


if __name__ == "__main__":
    main()
