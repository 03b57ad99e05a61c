"""Probes: pressure and velocity at fixed points over time (``probes.csv``).

``-gsph_probes "x,y;x,y;..."`` (3D: ``x,y,z``) names the points,
``-gsph_probe_every`` the simulated seconds between samples (0: every step;
else the stepper lands on the multiples of it, as on output times).  Each
sample is one row ``t, p_0, u_0, v_0[, w_0], p_1, ...`` in SI units, t = 0
(or the restart time) included.

The values are the run's own approximation at the points: the shape
functions of the fluid particles and boundary nodes at the current state
(values alone), applied to the particles' velocity parameters (75) and to
their Tait pressures (64).  The pressure is interpolated from the particles'
pressures rather than computed from an interpolated density: it is the
field the weak form integrates, and it stays continuous across the
interface of two fluids, where the density jumps.  A point with no fluid
particle in its support reads NaN.

A restarted run keeps the rows of ``probes.csv`` up to the restart time,
drops the later ones (written after the file it restarts from) and appends.
"""
from __future__ import annotations

import math
import os

import numpy as np

from . import fluid
from .interpolation import interpolate
from .monitor import timed
from .options import OptionError
from .series import Series, parse_rows

FILE = "probes.csv"


def parse_points(raw: str, dim: int = 2) -> np.ndarray:
    """``"x,y;x,y"`` (3D ``"x,y,z;..."``) -> an (n, dim) array; an
    :class:`OptionError` naming ``-gsph_probes`` otherwise (empty: no probes)."""
    what = "points " + ",".join("xyz"[:dim])
    return np.array(parse_rows(raw, "gsph_probes", dim, what),
                    dtype=float).reshape(-1, dim)


def header(n: int, dim: int = 2) -> str:
    quantities = ("p",) + tuple("uvw"[:dim])
    return ",".join(["t"] + [f"{q}_{k}" for k in range(n) for q in quantities])


class Probes:
    """The probes of one run (``run``: the Simulation)."""

    def __init__(self, run):
        self.run = run
        self.points = parse_points(run.opts.get("probes", ""), run.cfg.dim)
        self.last: np.ndarray | None = None   # the last sample's (n, 1 + dim) values
        path = (os.path.join(run.output_dir, FILE)
                if run.output_dir is not None and self.on else None)
        self.series = Series(path, header(len(self.points), run.cfg.dim).split(","),
                             run.opts.get("probe_every", 0.0), run.restarted is not None,
                             run.layout.rank, f"gsph_probes {run.opts.get('probes')!r}")

    @property
    def on(self) -> bool:
        return len(self.points) > 0

    @property
    def next_sample(self) -> float:
        """The next sample time the stepper lands on (inf: none, or every step)."""
        return self.series.next_sample if self.on else math.inf

    def start(self, t0: float) -> None:
        """Before the first step: the file and the sample of the start
        state, unless the file has one at ``t0`` already."""
        if not self.on:
            return
        if not self.series.start(t0):
            self.sample(t0)
        self.series.advance(t0)

    def after_step(self, t: float) -> None:
        if self.on and self.series.due(t):
            self.sample(t)
            self.series.advance(t)

    def sample(self, t: float) -> None:
        with timed("gsph.probes"):
            self.last = self.values()
        self.series.append(t, self.last.ravel())

    def values(self) -> np.ndarray:
        """(p, u, v[, w]) at each point from the current state (NaN where no
        fluid particle is in reach).  The boundary nodes' parameters are
        set from this state as the output does (:meth:`gsph.frames.Frames.
        sync_swarm`), then put back: the next step's drift must see the
        last evaluation's, so that probes leave the run as it is."""
        r = self.run
        x, v, rho = (np.array(a) for a in r.unpack(r.Y))
        ev, b, tab, n = r.evaluator, r.boundary, r.table, r.n_fluid
        vol = tab.mass / rho
        with b.kept():
            b.update_mirror(ev.approx, x, vol, rho, tab.rho0_p, tab.kappa_p)
            vn = b.nodal_velocity(v)
            p = fluid.tait_pressure(rho, tab.rho0_p, tab.kappa_p, r.cfg.gamma)
            if b.n:     # the boundary nodes' pressures, from their densities
                p = b.with_fixed(p, fluid.tait_pressure(b.rho, b.rho0, b.kappa, b.gamma))
        sf = ev.approx.shape_at(self.points, x, vol, b if b.n else None, gradients=False)
        out = interpolate(sf.indptr, sf.indices, sf.N,
                                 np.ascontiguousarray(np.column_stack([p, vn])))
        counts = np.concatenate([[0], np.cumsum(sf.indices < n)])
        seen = counts[sf.indptr[1:]] - counts[sf.indptr[:-1]] > 0
        out[~seen] = np.nan
        return out
