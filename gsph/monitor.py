"""Progress line and PETSc log stages/events (visible under ``-log_view``)."""
from __future__ import annotations

import resource
import sys
import time

from petsc4py import PETSc

_EVENTS: dict[str, PETSc.Log.Event] = {}
_STAGES: dict[str, PETSc.Log.Stage] = {}

EVENT_NAMES = ("gsph.neighbors", "gsph.shape", "gsph.nodal", "gsph.forces", "gsph.walls",
               "gsph.mass.assemble", "gsph.mass.solve", "gsph.rates",
               "gsph.integrate", "gsph.output", "gsph.init")


def event(name: str) -> PETSc.Log.Event:
    """A PETSc log event, created once; use as a context manager."""
    ev = _EVENTS.get(name)
    if ev is None:
        ev = _EVENTS[name] = PETSc.Log.Event(name)
    return ev


class _Timed:
    def __init__(self, ev):
        self.ev = ev

    def __enter__(self):
        self.ev.begin()

    def __exit__(self, *exc):
        self.ev.end()


def timed(name: str) -> _Timed:
    return _Timed(event(name))


def stage(name: str) -> PETSc.Log.Stage:
    st = _STAGES.get(name)
    if st is None:
        st = _STAGES[name] = PETSc.Log.Stage(name)
    return st


def max_rss_mb() -> float:
    """Peak resident set size of this process in MiB."""
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


class Progress:
    """One-line progress report every ``every`` wall seconds (0: each step,
    <0: never): simulated time, step, dt, ETA."""

    def __init__(self, t_end: float, every: float, stream=None, rank: int = 0):
        self.t_end = t_end
        self.every = every
        self.stream = stream or sys.stdout
        self.rank = rank
        self.t0 = time.perf_counter()
        self.last = -1e300
        self.t_start_sim = None

    def __call__(self, t: float, step: int, dt: float, force: bool = False):
        if self.every < 0 or self.rank != 0:
            return
        now = time.perf_counter()
        if self.t_start_sim is None:
            self.t_start_sim = t
        if not force and now - self.last < self.every:
            return
        self.last = now
        el = now - self.t0
        done = t - self.t_start_sim
        left = self.t_end - t
        eta = el / done * left if done > 0 else float("nan")
        print(f"t = {t:.6g} s / {self.t_end:.6g}  step {step}  dt = {dt:.3e} s  "
              f"elapsed {el:.1f} s  ETA {eta:.1f} s", file=self.stream, flush=True)
