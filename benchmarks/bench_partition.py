"""The decomposition's halos, offline: a particle set cut into P parts
without running P ranks.

For each P it cuts the set with the runs' own recursive coordinate
bisection (gsph/bisection.py) and, beside it, with slabs along x (the
quantiles of x, the one-dimensional bisection).  For each part it counts
the other parts' particles within the halo of its bounding box, along
every axis (two kernel supports, 2 x 2 x 1.3 dx with the defaults: the
halo particles a rank receives, gsph/parallel.py), and prints

- the imbalance: the largest part over the mean;
- halo/owned: the largest ratio over the parts and their mean;
- the ideal: a cube holding N/P particles inside the fluid, with side
  s = (N/P)^(1/3) dx, needs ((s + 2w)^3 - s^3) / s^3 (w the halo; a
  square in 2D); a real part at the fluid's edge needs less, so the
  bisection's ratio over the ideal can fall below 1.

The particle sets (``--set``):

- ``column``: the 3D dam break's initial column, a x a x 2a with
  ``--nx`` particles along a (79: 986,078 particles, the 1M case);
- ``frame``: the fluid region of a frame of a run (``--frame
  particles_NNNN.h5``) on a lattice ``--refine`` times finer, so that a
  small run's flow shape stands in for the same flow at a fine resolution.

    .venv/bin/python benchmarks/bench_partition.py                  # the 1M column
    .venv/bin/python benchmarks/bench_partition.py --set frame \\
        --frame out/particles_0015.h5 --refine 8 --dx 0.0057
    .venv/bin/python benchmarks/bench_partition.py --nx 8 --parts 2 4   # a smoke run
"""
from __future__ import annotations

import argparse
import time

import numpy as np

from gsph.bisection import bisect, boxes, near_box, owners

HALO_DX = 2.0 * 2.0 * 1.3        # two supports of the cubic spline at h = 1.3 dx


def column(nx: int) -> tuple[np.ndarray, float]:
    """The 3D dam break's column: nx x nx x 2nx particles at dx = 1."""
    g = [np.arange(nx), np.arange(nx), np.arange(2 * nx)]
    x = np.stack([a.ravel() for a in np.meshgrid(*g, indexing="ij")], axis=1) + 0.5
    return x.astype(float), 1.0


def refined_frame(path: str, refine: int, dx: float) -> tuple[np.ndarray, float]:
    """The fluid region of a frame on a lattice ``refine`` times finer: the
    fine lattice points nearest to the frame's fluid particles, as many as
    refine^dim per particle (the fluid's volume at the fine spacing).  The
    particles' own positions are not refined, since a run's particles are
    not a lattice (pairs closer than dx would put overlapping copies
    where the fine run has one particle per cell)."""
    import h5py
    from scipy.spatial import cKDTree
    with h5py.File(path, "r") as f:
        x = np.asarray(f["position"])[np.asarray(f["kind"]).ravel() == 0]
    d, fine = x.shape[1], dx / refine
    lo, hi = x.min(axis=0) - dx, x.max(axis=0) + dx
    axes = [lo[k] + fine * (np.arange(int(np.ceil((hi[k] - lo[k]) / fine))) + 0.5)
            for k in range(d)]
    grid = np.stack([a.ravel() for a in np.meshgrid(*axes, indexing="ij")], axis=1)
    dist, _ = cKDTree(x).query(grid)
    keep = np.argsort(dist, kind="stable")[:len(x) * refine ** d]
    return grid[np.sort(keep)], fine


def slabs(x: np.ndarray, parts: int) -> np.ndarray:
    """The slab of each particle: cuts at the quantiles of x."""
    s = np.sort(x[:, 0])
    n = len(s)
    cuts = [0.5 * (s[(r * n) // parts - 1] + s[(r * n) // parts]) for r in range(1, parts)]
    return np.searchsorted(np.array(cuts), x[:, 0], side="right")


def halo_ratios(x: np.ndarray, part: np.ndarray, parts: int, w: float) -> np.ndarray:
    """Each part's halo (other parts' particles within w of its box) over
    its own count."""
    lo, hi = boxes(x, part, parts)
    counts = np.bincount(part, minlength=parts)
    out = np.zeros(parts)
    for q in range(parts):
        if counts[q]:
            near = near_box(x, lo[q], hi[q], w)
            out[q] = (near.sum() - counts[q]) / counts[q]
    return out


def ideal(n: int, parts: int, w_dx: float, dim: int) -> float:
    """halo/owned of a cube (square) of n/parts particles inside the fluid."""
    s = (n / parts) ** (1.0 / dim)
    return ((s + 2.0 * w_dx) ** dim - s ** dim) / s ** dim


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--set", choices=("column", "frame"), default="column")
    ap.add_argument("--nx", type=int, default=79, help="column: particles along a")
    ap.add_argument("--frame", help="frame: an HDF5 frame of a run")
    ap.add_argument("--refine", type=int, default=8, help="frame: refinement per axis")
    ap.add_argument("--dx", type=float, help="frame: the run's particle spacing [m]")
    ap.add_argument("--parts", type=int, nargs="+",
                    default=[2, 4, 8, 16, 32, 64, 128, 256, 512, 1024])
    ap.add_argument("--halo-dx", type=float, default=HALO_DX,
                    help="the halo in particle spacings (default: two supports)")
    a = ap.parse_args(argv)
    if a.set == "frame":
        if not a.frame or not a.dx:
            ap.error("--set frame needs --frame and --dx")
        x, dx = refined_frame(a.frame, a.refine, a.dx)
        what = f"{a.frame} refined {a.refine}x"
    else:
        x, dx = column(a.nx)
        what = f"the 3D dam break's column, nx {a.nx}"
    n, dim = x.shape
    w = a.halo_dx * dx * (1.0 + 1e-9)
    print(f"# {what}: {n} particles, {dim}D, halo {a.halo_dx:g} dx")
    print("| P | owned (mean) | imbalance | halo/owned, bisection: max, mean | ideal cube "
          "| bisection max / ideal | slabs: halo/owned max | seconds |")
    print("|---|---|---|---|---|---|---|---|")
    worst = 0.0
    for parts in a.parts:
        t0 = time.perf_counter()
        part = owners(bisect(x, parts), x)
        counts = np.bincount(part, minlength=parts)
        r = halo_ratios(x, part, parts, w)
        rs = halo_ratios(x, slabs(x, parts), parts, w)
        best = ideal(n, parts, a.halo_dx, dim)
        worst = max(worst, r.max() / best)
        print(f"| {parts} | {n / parts:.0f} | {counts.max() / counts.mean():.3f} "
              f"| {r.max():.3f}, {r.mean():.3f} | {best:.3f} | {r.max() / best:.2f} "
              f"| {rs.max():.3f} | {time.perf_counter() - t0:.1f} |", flush=True)
    print(f"# the largest bisection / ideal over P: {worst:.2f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
