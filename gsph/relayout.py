"""A new particle set between steps: inflow/outflow and migration.

Both stop the TS after a step (converged reason USER), move rows and go
on with the same TS on a new state Vec (:meth:`Relayout.new_layout`).  The
rows move with their integrator history packed as one array
(:func:`gsph.table.pack_history`): survivors keep their values bit for bit.

- **Inflow/outflow** (serial; case.inlets, case.outlets): particles due at
  an inlet enter with ids from a counter above every id in use, v = U and
  the history of a particle moving at U; particles past an outlet leave.
  :class:`Ledger` counts what entered and left for the mass check.
- **Migration** (several ranks): particles that left their part move to
  their new rank with DMSwarm.migrate (gsph/layout.py).
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from . import state
from .evaluation import Evaluation
from .particles import FLUID
from .table import pack_history, unpack_history


@dataclass
class Ledger:
    """What entered and left (inflow, outflow), the ids in use."""
    total_mass_initial: float
    next_id: int
    id_sums: np.ndarray = field(default_factory=lambda: np.zeros(2, dtype=np.int64))
    n_injected: int = 0
    n_removed: int = 0
    mass_injected: float = 0.0
    mass_removed: float = 0.0
    n_resizes: int = 0

    @property
    def expected_mass(self) -> float:
        """The total physical mass of the fluid: initial + entered - left."""
        return self.total_mass_initial + self.mass_injected - self.mass_removed


class Relayout:
    """Resizes and migrations of one run (``run``: the Simulation)."""

    def __init__(self, run):
        self.run = run
        self.pending = None      # ("resize", (add, remove)) or ("migrate", rebalance)

    # ------------------------------------------------------ inflow, outflow
    def constrain_inlets(self) -> None:
        """The inlets' buffer particles: velocity parameters v = U, no
        acceleration (also in the integrator's history: the predictor-
        corrector's rates, the last acceleration and the mass-KSP guess)."""
        r = self.run
        if not r.case.inlets:
            return
        n, d = r.n_fluid, r.dim
        x, v, _ = state.split(r.Y.getArray(), d, n)
        rates = r.stepper.rates(writable=True)
        rv = state.split(rates, d, n)[1] if rates is not None else None
        for inlet in r.case.inlets:
            m = inlet.in_buffer(x)
            if not m.any():
                continue
            v[m] = inlet.velocity
            if rv is not None:
                rv[m] = 0.0
            if r.evaluator.last is not None:
                r.evaluator.last.acceleration[m] = 0.0
            r.table.ksp_guess[m] = 0.0

    def inflow_changes(self, t: float):
        """The particles due at the inlets by time ``t`` (a dict of their
        fields, or None) and the mask of those past an outlet (or None);
        None if nothing enters or leaves."""
        r = self.run
        add = [a for a in (inlet.due(t) for inlet in r.case.inlets) if a is not None]
        x, _, _ = r.unpack(r.Y)
        remove = np.zeros(r.n_fluid, dtype=bool)
        for outlet in r.case.outlets:
            remove |= outlet.leaving(x)
        if not add and not remove.any():
            return None
        new = ({k: np.concatenate([a[k] for a in add]) for k in add[0]} if add else None)
        return new, (remove if remove.any() else None)

    def resize(self, add: dict | None, remove: np.ndarray | None) -> None:
        """Fluid particles enter (``add``: position, velocity (parameters),
        density, mass, fluid) and leave (``remove``: mask of the fluid rows).
        The state Vec, the swarm (fluid rows first, then the walls and
        boundary nodes) and the last evaluation are rebuilt for the new set."""
        r = self.run
        n, d, led, tab = r.n_fluid, r.dim, r.ledger, r.table
        keep = np.ones(n, dtype=bool) if remove is None else ~np.asarray(remove, dtype=bool)
        na = 0 if add is None else len(add["position"])
        z1, z2 = np.zeros(na), np.zeros((na, d))
        vin = z2 if add is None else np.asarray(add["velocity"], dtype=float).reshape(na, d)

        def cat(old, new):
            return np.ascontiguousarray(np.concatenate([np.asarray(old)[keep], new]))

        x, v, rho = r.unpack(r.Y)
        x2 = cat(x, z2 if add is None else np.asarray(add["position"], dtype=float))
        v2, r2 = cat(v, vin), cat(rho, z1 if add is None else
                                  np.asarray(add["density"], dtype=float))
        m_in = z1 if add is None else np.asarray(add["mass"], dtype=float)
        f_in = np.zeros(na, dtype=int) if add is None else np.asarray(add["fluid"], dtype=int)
        ids_in = led.next_id + np.arange(na, dtype=np.int64)
        ev = r.evaluator.last
        rates = r.stepper.rates()
        # the history of a particle moving at U: rates [U, 0, 0], no acceleration
        hist = np.concatenate([pack_history(rates, n, ev.acceleration, ev.move_velocity,
                                            tab.ksp_guess, d)[keep],
                               pack_history(np.concatenate([vin.ravel(), z2.ravel(), z1]),
                                            na, z2, vin, z2, d)])
        if remove is not None:
            gone = ~keep
            led.n_removed += int(gone.sum())
            led.mass_removed += float(tab.mass[gone].sum())
            ids_out = tab.ids[gone].astype(np.int64)
            led.id_sums -= np.array([ids_out.sum(), (ids_out * ids_out).sum()])
        led.n_injected += na
        led.mass_injected += float(m_in.sum())
        led.id_sums += np.array([ids_in.sum(), (ids_in * ids_in).sum()])
        led.next_id += na
        n2 = int(keep.sum()) + na
        r.n_fluid_global = n2
        tab.take(keep)
        tab.append(ids_in, m_in, f_in)
        packed, acc, vmove, tab.ksp_guess = unpack_history(hist, d)
        # the swarm: the fluid rows anew, the walls and boundary nodes as they are
        p = r.particles
        fields = {k: p.get(k) for k in p.names()}
        fl = {"position": x2, "nodal_velocity": v2,
              "velocity": cat(fields["velocity"][:n], vin), "density": r2,
              "mass": tab.mass, "volume": tab.mass / r2,
              "pressure": cat(fields["pressure"][:n], z1), "normal": np.zeros((n2, d)),
              "fluid": tab.fluid_id, "kind": np.full(n2, FLUID), "id": tab.ids,
              "mls_fallback": np.zeros(n2, dtype=int)}
        if "history" in fields:         # several ranks only
            fl["history"] = np.zeros((n2, fields["history"].shape[1]))
        r.frames.fields_current = False
        p.fill({k: np.concatenate([np.asarray(fl[k]).astype(fields[k].dtype),
                                   fields[k][n:]]) for k in fields})
        # the last evaluation, for the new particle set (the leapfrog's drift
        # uses its shape functions)
        nodes = r.layout.extend(x2, v2, r2, tab, n2)
        xw = r.evaluator.approx.wrap(x2)
        r.boundary.update_mirror(r.evaluator.approx, xw, tab.mass / r2, r2, tab.rho0_p,
                                 tab.kappa_p)
        r.evaluator.last = Evaluation(
            r.evaluator.particle_shape(xw, nodes), cat(ev.interpolated_velocity, vin),
            vmove, acc, cat(ev.density_rate, z1), cat(ev.force, z2),
            cat(ev.lumped_mass, m_in), cat(ev.pressure_q, z1), ev.n_wall_contacts)
        self.new_layout(x2, v2, r2, packed if rates is not None else None)
        led.n_resizes += 1

    # ------------------------------------------------------------ migration
    def migrate(self, rebalance: bool) -> None:
        """Move the particles that left their part to their new rank,
        carrying the integrator history along, then rebuild the state Vec."""
        r = self.run
        n, tab, ev = r.n_fluid, r.table, r.evaluator.last
        r.frames.fields_current = False
        x, v, rho = (np.array(a) for a in r.unpack(r.Y))
        rates = r.stepper.rates()
        has_rates = r.layout.allreduce(int(rates is not None), "max")
        hist = pack_history(rates, n, ev.acceleration, ev.move_velocity, tab.ksp_guess, r.dim)
        p = r.particles
        with p.fields("position", "nodal_velocity", "density", "mass", "history") as (
                X, V, R, M, H):
            X[:n], V[:n], R[:n, 0], M[:n, 0], H[:n] = x, v, rho, tab.mass, hist
        r.layout.migrate(p, x, rebalance, n)
        # this rank's particles: fluid by id, then its walls (rank 0)
        fields = {k: p.get(k) for k in p.names()}
        order = np.lexsort((fields["id"], fields["kind"]))
        for k, a in fields.items():
            p.set(k, a[order])
        nf = int((fields["kind"][order] == FLUID).sum())
        fl = slice(0, nf)
        tab.ids = fields["id"][order][fl].astype(np.int64)
        tab.mass = fields["mass"][order][fl].copy()
        tab.set_fluid(fields["fluid"][order][fl])
        packed, ev.acceleration, ev.move_velocity, tab.ksp_guess = unpack_history(
            fields["history"][order][fl], r.dim)
        self.new_layout(fields["position"][order][fl],
                        fields["nodal_velocity"][order][fl],
                        fields["density"][order][fl], packed if has_rates else None)

    def new_layout(self, x, v, rho, packed) -> None:
        """The state Vec of the new particle set and the TS on it, with the
        integrator history ``packed`` (the predictor-corrector's rates or
        None); the old layout's Vecs are freed."""
        r = self.run
        r.Y.destroy()
        r.Y = r.layout.state_vec(len(rho), state.width(r.dim))
        r.Y.getArray()[:] = state.join(x, v, rho)
        r.walls.reset_pairs()             # another particle set
        r.stepper.relayout(r.Y, packed)
