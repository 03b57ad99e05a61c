"""Conservation sums and ``summary.json``.

:meth:`Diagnostics.conserved` gives the fluid's momentum ``sum m_i v^_i``
and energy: kinetic ``sum m_i |v^_i|^2 / 2``, potential ``-sum m_i
g.(x_i - x_ref)`` (x_ref: the initial fluid's lowest point along g) and the
Tait internal energy ``sum m_i e(rho_i)``; :func:`summary` the run's figures
with their drifts and the mass identity (57) of the row-sum lumping.
"""
from __future__ import annotations

import numpy as np

from . import fluid
from .monitor import max_rss_mb
from .particles import FLUID


class Diagnostics:
    """Momentum and energy of the fluid, over all ranks."""

    def __init__(self, case, layout, gamma: float, kappa: float):
        self.layout, self.gamma, self.kappa = layout, gamma, kappa
        self.gravity = np.asarray(case.gravity, dtype=float)
        xf0 = np.asarray(case.fluid_position, dtype=float)
        g = self.gravity
        # reference of the potential energy: the initial fluid's lowest point
        self.x_ref = (xf0[np.argmax(xf0 @ g)] if (len(xf0) and np.any(g))
                      else np.zeros(len(g)))
        self.initial: dict | None = None

    def conserved(self, x, vhat, rho, mass, rho0_p, kappa_p) -> dict:
        m, g = mass, self.gravity
        kin = 0.5 * float((m * (vhat ** 2).sum(1)).sum())
        pot = -float((m * ((x - self.x_ref) @ g)).sum())
        inner = float((m * fluid.tait_internal_energy(rho, rho0_p, kappa_p,
                                                      self.gamma)).sum())
        mom = (m[:, None] * vhat).sum(0)
        *mom, kin, pot, inner = (float(a) for a in self.layout.allreduce(
            np.array([*mom, kin, pot, inner])))
        return {"momentum": mom, "kinetic": kin,
                "potential": pot, "internal": inner, "energy": kin + pot + inner}


def summary(run) -> dict:
    """The figures of ``summary.json`` (``run``: the Simulation)."""
    lay, ev, ts = run.layout, run.evaluator, run.stepper.ts
    steps = run.step_count
    # a restarted run's speed counts the steps of this process only
    ran = steps - (run.restarted.step if run.restarted is not None else 0)
    n_all = run.n_fluid_global + run.n_wall + run.n_fixed
    its = run.consistent.iterations if run.consistent else []
    lumped = (float(ev.last.lumped_mass.sum()) + ev.stats.lumped_boundary
              if ev.last is not None else 0.0)
    mass_final, lumped, n_fb, n_guard = lay.allreduce(np.array(
        [float(run.table.mass.sum()), lumped, ev.stats.fallback_fraction * run.n_fluid,
         ev.guarded_fraction * run.n_fluid]))
    o, cfg, wall = run.opts, run.cfg, run.stepper.wall_seconds
    s = {
        "case": run.case.name, "dim": run.dim,
        "n_fluid": run.n_fluid_global, "n_wall": run.n_wall,
        "wall_model": run.walls.model,
        # ghost nodes: how many the final state's particles give (not in the frames)
        "n_fixed": (int(lay.allreduce(run.boundary.ghost_count(
            run.evaluator.approx.wrap(np.array(run.unpack(run.Y)[0]))))) if run.boundary.follow
                    else run.n_fixed),
        "wall_nodes_layout": ("ghosts" if run.boundary.follow else
                              "rows" if run.boundary.n else "none"),
        "ranks": lay.size,
        "steps": steps,
        "final_time": ts.getTime() if ts else 0.0,
        "wall_seconds": wall,
        "steps_this_run": ran,
        "particle_steps_per_second": n_all * ran / wall if wall else 0.0,
        "rhs_evaluations": ev.stats.n_evaluations,
        "mass": o["mass"], "mass_solver": cfg.mass_solver,
        "quadrature": o["quadrature"], "shape": o["shape"], "weight": o["weight"],
        "kernel": o["kernel"], "move": o["move"],
        "ts_type": ts.getType() if ts else None, "scheme": o["scheme"],
        "h": cfg.h, "dx": run.case.dx, "c0": cfg.c0, "mu": cfg.mu,
        "wall_strength": cfg.wall_A,
        "total_mass_initial": run.ledger.total_mass_initial,
        "total_mass_final": float(mass_final),
        # (57): the row-sum masses of the fluid (and boundary) nodes
        "total_lumped_mass_final": float(lumped),
        "mass_ksp_iterations_mean": float(np.mean(its)) if its else 0.0,
        "mls_fallback_fraction": float(n_fb) / max(run.n_fluid_global, 1),
        "mls_cond_max": o["mls_cond_max"], "mls_grad_max": o["mls_grad_max"],
        "delta": o["delta"], "delta_hydrostatic": o["delta_hydrostatic"],
        "shift": o["shift"], "lumped_min": o["lumped_min"],
        "lumped_guarded_fraction": float(n_guard) / max(run.n_fluid_global, 1),
        # the smallest row-sum mass over its particle's mass, over the run
        "lumped_ratio_min": _finite(lay.allreduce(ev.lumped_ratio_min, "min")),
        "max_rss_mb": lay.allreduce(max_rss_mb(), "max"),
    }
    s.update(lay.summary())
    if run.case.open:      # inflow/outflow: what entered and what left
        led = run.ledger
        s.update({"n_fluid_initial": run.n_fluid_global - led.n_injected + led.n_removed,
                  "n_injected": led.n_injected, "n_removed": led.n_removed,
                  "mass_injected": led.mass_injected, "mass_removed": led.mass_removed,
                  "total_mass_expected": led.expected_mass, "resizes": led.n_resizes})
    s.update(_conservation(run))
    s.update(run.stepper.sensors.summary())
    if hasattr(run.quadrature, "summary"):
        s.update(run.quadrature.summary())
    if run.case.summary is not None:
        s.update(run.case.summary(run.view))
    if o["scheme"] == "projection" and hasattr(run.stepper.ctx, "summary"):
        s.update(run.stepper.ctx.summary())
    return s


def _conservation(run) -> dict:
    """Initial and final momentum and energy, their drifts, and the mass
    identity (57) of the row-sum lumping."""
    d, lay, ev, t = run.diagnostics, run.layout, run.evaluator, run.table
    c0 = d.initial
    if c0 is None or run.n_fluid_global == 0:
        return {}
    x, _, rho = run.unpack(run.Y)
    fields = run.current_fields
    if fields is not None:
        vhat = np.asarray(fields["velocity"])[np.asarray(fields["kind"]) == FLUID]
    else:
        vhat = ev.last.interpolated_velocity
    c1 = d.conserved(x, vhat, rho, t.mass, t.rho0_p, t.kappa_p)
    m = run.ledger.expected_mass
    # momentum drift relative to sum m |v^| (the drop's momentum is 0)
    pscale = max(lay.allreduce(float((t.mass * np.sqrt((vhat ** 2).sum(1))).sum())),
                 1e-300)
    escale = max(abs(c0["energy"]), 1e-300)
    lumped = (lay.allreduce(float(ev.last.lumped_mass.sum()) + ev.stats.lumped_boundary)
              if ev.last is not None else m)
    return {"momentum_initial": c0["momentum"], "momentum_final": c1["momentum"],
            "momentum_drift": _length(np.subtract(c1["momentum"], c0["momentum"])) / pscale,
            "energy_initial": c0, "energy_final": c1,
            "energy_drift": (c1["energy"] - c0["energy"]) / escale,
            "mass_drift": (lumped - m) / m}


def _length(v) -> float:
    """|v| (2D: by hypot, as the summaries before 3D were)."""
    return float(np.hypot(*v) if len(v) == 2 else np.sqrt(np.dot(v, v)))


def _finite(value: float) -> float | None:
    """``value``, or None where nothing was measured (inf)."""
    return float(value) if np.isfinite(value) else None
