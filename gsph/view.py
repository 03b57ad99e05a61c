"""A read-only view of a run, for the cases' observers and the quadratures.

Cases (``on_step``, ``on_output``, ``summary``) and quadrature variants
(``setup``, ``points``, ``pre_step``, ``post_step``) see the run through a
:class:`RunView`: time, step, the state as read-only arrays, the particles'
own arrays, the last output's fields, the method's constants, collectives
and the shape functions at given points.  They never touch the TS or the
state Vec.
"""
from __future__ import annotations

import numpy as np


def _readonly(a: np.ndarray) -> np.ndarray:
    v = np.asarray(a).view()
    v.flags.writeable = False
    return v


def writeable(a) -> np.ndarray:
    """``a`` where it is writeable, else a copy: the arrays a kernel takes.
    Numba compiles a kernel once per writeable flag of its arguments, and the
    two variants may round differently, so a run that passed both (a read-only
    view here, the TS's stage there) would not repeat to the bit."""
    a = np.asarray(a)
    return a if a.flags.writeable else a.copy()


class RunView:
    """What a case or a quadrature may read of the run ``run``."""

    def __init__(self, run):
        self._run = run

    # ------------------------------------------------------------ the run
    @property
    def time(self) -> float:
        return self._run.time

    @property
    def step(self) -> int:
        return self._run.step_count

    @property
    def case(self):
        return self._run.case

    @property
    def opts(self) -> dict:
        return self._run.opts

    @property
    def cfg(self):
        """The method's constants (:class:`gsph.config.Config`)."""
        return self._run.cfg

    @property
    def dx(self) -> float:
        return float(self._run.case.dx)

    @property
    def output_dir(self) -> str | None:
        return self._run.output_dir

    @property
    def rank(self) -> int:
        return self._run.layout.rank

    # ------------------------------------------------------------ the state
    def state(self):
        """This rank's fluid positions, velocity parameters and densities."""
        x, v, rho = self._run.unpack(self._run.Y)
        return _readonly(x), _readonly(v), _readonly(rho)

    @property
    def n_fluid(self) -> int:
        return self._run.n_fluid

    @property
    def mass(self) -> np.ndarray:
        return _readonly(self._run.table.mass)

    @property
    def fluid_id(self) -> np.ndarray:
        return _readonly(self._run.table.fluid_id)

    @property
    def fields(self) -> dict | None:
        """The last output's fields on this rank (None before it)."""
        return self._run.current_fields

    @property
    def interpolated_velocity(self) -> np.ndarray | None:
        """v^ (75) of the last evaluation (a stage of the last step)."""
        ev = self._run.evaluator.last
        return None if ev is None else _readonly(ev.interpolated_velocity)

    @property
    def move_velocity(self) -> np.ndarray | None:
        """The velocity the particles moved with in the last evaluation."""
        ev = self._run.evaluator.last
        return None if ev is None else _readonly(ev.move_velocity)

    # --------------------------------------------------------- collectives
    def allreduce(self, value, op: str = "sum"):
        return self._run.layout.allreduce(value, op)

    def gather_fluid(self) -> dict[str, np.ndarray]:
        """Every fluid particle's x, v, rho, mass and fluid id, by global id,
        on every rank."""
        return self._run.gather_fluid()

    # ------------------------------------------------- the approximation
    def shape_at(self, xq, x, rho):
        """Shape functions of the particles (positions ``x``, densities
        ``rho``) and the boundary nodes at the points ``xq``, periodic images
        included (14)/(15)."""
        return self._run.shape_at(writeable(xq), writeable(x), writeable(rho))
