"""The ``restart`` group of every output file, and reading it back.

A restart continues bit for bit: besides the particle fields a file holds
the integrator history (the predictor-corrector's rates), the last
evaluation's acceleration and motion velocity, the mass KSP's guess, the
output bookkeeping, the inflow ledger, the case's, the inlets' and the
quadrature's own records and the run's options (``run``: the
:class:`gsph.simulation.Simulation`).  Per-particle arrays are stored in
global id order, so a file restarts on any number of ranks.
"""
from __future__ import annotations

import json
import os

import numpy as np

from . import restart, state


def restart_data(run) -> tuple[dict[str, np.ndarray], dict]:
    """The restart group: arrays and attributes."""
    data: dict[str, np.ndarray] = {}
    ids, lay, n, d = run.table.ids, run.layout, run.n_fluid, run.dim
    g = lambda a: lay.by_id(ids, a)     # noqa: E731 - rows in global id order
    rates = run.stepper.rates()
    if rates is not None:
        data["rates"] = state.join(*(g(a) for a in state.split(rates, d, n)))
    last = run.evaluator.last
    if last is not None:
        data["acceleration"] = g(np.asarray(last.acceleration))
        data["move_velocity"] = g(np.asarray(last.move_velocity))
    data["ksp_guess"] = g(np.asarray(run.table.ksp_guess))
    fr = run.frames.list
    data["frame_time"] = np.array([f[0] for f in fr], dtype=float)
    data["frame_name"] = np.array([f[1] for f in fr], dtype="S")
    data["frame_n"] = np.array([f[2] for f in fr], dtype=np.int64)
    case = run.case
    if case.state is not None:
        for k, v in case.state().items():
            data[f"case/{k}"] = np.asarray(v)
    if hasattr(run.quadrature, "state"):
        for k, v in run.quadrature.state().items():
            data[f"quadrature/{k}"] = np.asarray(v)
    for i, inlet in enumerate(case.inlets):
        for k, v in inlet.state().items():
            data[f"inlet/{i}/{k}"] = np.asarray(v)
    led = run.ledger
    ts = run.stepper.ts
    attrs = {"next_output": run.frames.next_output, "frame_index": run.frames.index,
             "conserved_initial": json.dumps(run.diagnostics.initial),
             "x_ref": np.asarray(run.diagnostics.x_ref),
             "scheme": run.opts["scheme"],
             "ts_type": ts.getType() if ts is not None else "",
             "total_mass_initial": led.total_mass_initial,
             "n_injected": led.n_injected, "n_removed": led.n_removed,
             "mass_injected": led.mass_injected, "mass_removed": led.mass_removed,
             "next_id": led.next_id,
             "options": json.dumps(run.options_used, sort_keys=True)}
    return data, attrs


def restore_bookkeeping(run, r: restart.RestartData) -> None:
    """Everything but the state and the integrator history (which
    :meth:`gsph.stepping.Stepper.setup` restores) from the file ``r``."""
    run.step_count = r.step
    fr = run.frames
    fr.next_output = float(r.attrs.get("next_output", r.time))
    # an output file stores the output time it was written at: the next
    # one comes after it (else a restart writes a frame one step in)
    fr.advance(r.time)
    led = run.ledger
    led.total_mass_initial = float(r.attrs.get("total_mass_initial",
                                               run.table.mass.sum()))
    fr.index = int(r.attrs.get("frame_index", 0))
    run.diagnostics.initial = json.loads(r.attrs.get("conserved_initial", "null"))
    if "x_ref" in r.attrs:
        run.diagnostics.x_ref = np.asarray(r.attrs["x_ref"], dtype=float)
    same_dir = (run.output_dir is not None and os.path.abspath(run.output_dir)
                == r.directory)
    if same_dir and "frame_time" in r.arrays:
        names = [n.decode() if isinstance(n, bytes) else str(n)
                 for n in r.arrays["frame_name"]]
        fr.list = [(float(t), nm, int(k)) for t, nm, k in
                   zip(r.arrays["frame_time"], names, r.arrays["frame_n"])]
    if "ksp_guess" in r.arrays:
        run.table.ksp_guess = np.array(r.arrays["ksp_guess"], dtype=float)[run.file_rows]
    led.n_injected = int(r.attrs.get("n_injected", 0))
    led.n_removed = int(r.attrs.get("n_removed", 0))
    led.mass_injected = float(r.attrs.get("mass_injected", 0.0))
    led.mass_removed = float(r.attrs.get("mass_removed", 0.0))
    led.next_id = int(r.attrs.get("next_id", led.next_id))
    for i, inlet in enumerate(run.case.inlets):
        inlet.load_state(r.prefixed(f"inlet/{i}"))
    if run.case.load_state is not None:
        run.case.load_state(r.prefixed("case"))
    if hasattr(run.quadrature, "load_state"):
        q = r.prefixed("quadrature")
        if q:
            run.quadrature.load_state(q)


def local_packed(packed: np.ndarray, n_global: int, rows: np.ndarray,
                 dim: int = 2) -> np.ndarray:
    """A global [x, v, rho] array (by id, as in a file) -> the rows ``rows``."""
    return state.rows_of(packed, dim, rows, n_global)
