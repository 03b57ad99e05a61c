"""Time stepping through PETSc TS.

The state Vec packs the fluid unknowns ``Y = [x (n*dim), v (n*dim), rho (n)]``
and the right-hand side is ``dx/dt = v^`` (75)-(76) (or v, or XSPH),
``dv/dt = a`` from ``M a = F`` (35), ``drho/dt`` from (70).

Default scheme: :class:`PredictorCorrector`, a TS of type ``python`` running
the paper's predictor-corrector (108)-(110) with the economy
``a^k ~ a^(k-1/2)``: the rates of the previous corrector serve the
predictor, so one step costs one RHS evaluation::

    Y^P     = Y^k + dt/2 F^(k-1/2)
    F^(k+1/2) = F(t + dt/2, Y^P)
    Y^(k+1) = 2 Y^C - Y^k = Y^k + dt F^(k+1/2)

(the explicit midpoint rule).  ``-gsph_scheme leapfrog`` selects
:class:`Leapfrog` instead (kick-drift-kick, also one evaluation per step,
energy-conserving for the acoustic modes that the economy amplifies).  Any
explicit ``-ts_type`` (``rk -ts_rk_type 2b`` is the same midpoint rule
without the economy, ``euler``, ``ssp``...) runs instead when given on the
command line.
"""
from __future__ import annotations

import math

import numba
import numpy as np
from petsc4py import PETSc

from . import state


class PredictorCorrector:
    """Context of a ``TS.Type.PYTHON`` stepping (108)-(110).

    ``rates`` holds F^(k-1/2), the integrator history (restart needs it)."""

    def __init__(self):
        self.rates: PETSc.Vec | None = None
        self.work: PETSc.Vec | None = None
        self.evaluations = 0

    def reset(self, ts=None):
        for v in (self.rates, self.work):
            if v is not None:
                v.destroy()
        self.rates = self.work = None

    def step(self, ts: PETSc.TS) -> None:
        t = ts.getTime()
        dt = ts.getTimeStep()
        Y = ts.getSolution()
        if self.rates is None:
            self.rates = Y.duplicate()
            self.work = Y.duplicate()
            ts.computeRHSFunction(t, Y, self.rates)     # F^0 starts the scheme
            self.evaluations += 1
        # predictor (108): half step with the previous midpoint rates
        Y.copy(self.work)
        self.work.axpy(0.5 * dt, self.rates)
        # corrector (109): rates at the predicted state, kept for next step
        ts.computeRHSFunction(t + 0.5 * dt, self.work, self.rates)
        self.evaluations += 1
        # update (110): Y^(k+1) = 2 Y^C - Y^k = Y^k + dt F(P)
        Y.axpy(dt, self.rates)
        ts.setTime(t + dt)    # a python TS does not advance time itself


class Leapfrog:
    """Context of a ``TS.Type.PYTHON`` running the paper's implementation
    listing (steps I-X, its "leap-frog") as kick-drift-kick::

        v^(k+1/2) = v^k + dt/2 a^k
        x^(k+1)   = x^k + dt v^(x^k, v^(k+1/2))        (75)
        rho^(k+1) = rho^k + dt D(x^k, v^(k+1/2))      (70)
        a^(k+1)   = a(x^(k+1), rho^(k+1), v^(k+1/2))  (35)
        v^(k+1)   = v^(k+1/2) + dt/2 a^(k+1)

    One evaluation per step; the drift reuses the shape functions of the
    previous evaluation (at x^k).  For the pressure-velocity pair it is the
    Stoermer-Verlet scheme, neutrally stable for oscillations with
    omega dt < 2, where (108)-(110) with the economy amplifies them."""

    #: the drift takes the shape functions of the evaluation before it
    reuses_shape_functions = True

    def __init__(self, evaluate, drift, last_evaluation, dim: int = 2):
        # evaluate(x, v, rho, t) -> the evaluation (its .acceleration);
        # drift(ev, x, v, rho) -> (dx/dt, drho/dt) with the shape functions
        # (and the stabilisers' terms) of the evaluation ev;
        # last_evaluation() -> the evaluation of a^k (after any relayout of
        # the particles), or None before the first
        self.evaluate, self.drift = evaluate, drift
        self.last_evaluation = last_evaluation
        self.dim = dim
        self.evaluations = 0

    def step(self, ts: PETSc.TS) -> None:
        t = ts.getTime()
        dt = ts.getTimeStep()
        Y = ts.getSolution()
        y = Y.getArray()
        last = self.last_evaluation()
        x, v, rho = state.split(y, self.dim)
        if self.evaluations == 0 or last is None:
            last = self.evaluate(x, v, rho, t)
            self.evaluations += 1
        v += 0.5 * dt * last.acceleration                      # kick
        vmove, drho = self.drift(last, x, v, rho)
        x += dt * vmove                                         # drift
        rho += dt * drho
        ev = self.evaluate(x, v, rho, t + dt)
        self.evaluations += 1
        v += 0.5 * dt * ev.acceleration                        # kick
        ts.setTime(t + dt)


def stable_dt(h: float, c0: float, vmax: float, amax: float, mu: float,
              rho_min: float, c_cfl: float, c_visc: float, c_force: float) -> float:
    """Explicit limits (section 8): CFL ``C h/(c0 + max|v|)``, viscous
    ``C rho h^2/mu`` and force ``C sqrt(h/max|a|)``."""
    dt = c_cfl * h / (c0 + vmax)
    if mu > 0.0:
        dt = min(dt, c_visc * rho_min * h * h / mu)
    if amax > 0.0 and math.isfinite(amax):
        dt = min(dt, c_force * math.sqrt(h / amax))
    return dt


@numba.njit(cache=True)
def max_norm(a) -> float:
    """``max_i |a_i|`` over the rows of ``a`` (n >= 1 rows), for the limits
    of :func:`stable_dt`: ``np.sqrt((a ** 2).sum(1)).max()`` in one compiled
    pass, with the same sums (and NaN if a row is NaN); numpy's reduction
    along the rows of an (n, 2) array costs milliseconds at 10^5 rows."""
    m = -np.inf
    for i in range(a.shape[0]):
        s = a[i, 0] * a[i, 0]
        for c in range(1, a.shape[1]):
            s += a[i, c] * a[i, c]
        r = math.sqrt(s)
        if r > m:
            m = r
        elif r != r:
            return np.nan
    return m


@numba.njit(cache=True)
def state_in_range(y, x, rho, box, rho0) -> bool:
    """True when every entry of the state ``y`` is finite, every position
    ``x`` inside ``box`` (xmin, xmax, ymin, ymax[, zmin, zmax]) and every ``rho / rho0``
    in [0.5, 2]: the per-step check of a sound state in one compiled pass
    (the numpy expressions of the diagnosis, which names the particles,
    made about ten temporary arrays a step)."""
    for k in range(y.shape[0]):
        if not math.isfinite(y[k]):
            return False
    for i in range(x.shape[0]):
        for c in range(x.shape[1]):
            if x[i, c] < box[2 * c] or x[i, c] > box[2 * c + 1]:
                return False
        r = rho[i] / rho0[i]
        if r < 0.5 or r > 2.0:
            return False
    return True


def restore_history(ctx, Y: PETSc.Vec, rates) -> None:
    """After a restart: the predictor-corrector's F^(k-1/2) from the file
    (``rates``; None starts the scheme afresh from F^k); the leapfrog needs
    only the last evaluation, which the simulation restores."""
    if isinstance(ctx, PredictorCorrector):
        ctx.reset()
        if rates is not None and len(rates) == Y.getLocalSize():
            ctx.rates = Y.duplicate()
            ctx.work = Y.duplicate()
            ctx.rates.getArray()[:] = rates
    elif isinstance(ctx, Leapfrog):
        ctx.evaluations = 1


def create_ts(comm, rhs, Y: PETSc.Vec, t_end: float, dt0: float,
              prestep, poststep, scheme: str = "pc", leapfrog=None,
              t0: float = 0.0, step0: int = 0, context=None, dim: int = 2):
    """Create and configure the TS (``setFromOptions`` called once here);
    ``t0``/``step0`` continue a restarted run (``-ts_max_steps`` counts the
    steps of the whole run); ``leapfrog``: the (evaluate, drift,
    last_evaluation) callables of :class:`Leapfrog`; ``context``: a step
    context of its own (the projection's) instead of either; ``dim``: the
    state's, whose fields the TS's DM names (:func:`gsph.state.field_dm`)."""
    ts = PETSc.TS().create(comm=comm)
    ts.setProblemType(PETSc.TS.ProblemType.NONLINEAR)
    ts.setDM(state.field_dm(Y, dim))        # before the RHS, which the DM keeps
    F = Y.duplicate()
    ts.setRHSFunction(rhs, F)
    if context is not None:
        ctx = context
    else:
        ctx = PredictorCorrector() if scheme == "pc" else Leapfrog(*leapfrog)
    ts.setType(PETSc.TS.Type.PYTHON)
    ts.setPythonContext(ctx)
    ts.setTime(t0)
    ts.setStepNumber(step0)
    ts.setTimeStep(dt0)
    ts.setMaxTime(t_end)
    ts.setMaxSteps(10 ** 9)
    ts.setExactFinalTime(PETSc.TS.ExactFinalTime.MATCHSTEP)
    opts = PETSc.Options()
    if not opts.hasName("ts_adapt_type"):
        opts.setValue("ts_adapt_type", "none")   # the CFL dt is ours
    ts.setPreStep(prestep)
    ts.setPostStep(poststep)
    ts.setFromOptions()
    return ts, ctx
