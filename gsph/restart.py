"""Checkpoint/restart: every output file of a run is also a restart file.

A file written by :func:`gsph.output.write_particles` carries, besides the
particle fields, a group ``restart`` (see ``Simulation.restart_data``):

- datasets: ``rates`` (the predictor-corrector history F^(k-1/2), the
  ``a^k ~ a^(k-1/2)`` economy of (108)-(110)), ``acceleration`` and
  ``move_velocity`` of the last evaluation (the next Delta t and the KSP
  initial guess depend on them), ``frame_time``/``frame_name``/``frame_n``
  (the XDMF series so far), ``case/*`` (the case's own records, e.g. the
  dam break front) and ``quadrature/*`` (moving quadrature points);
- attributes: ``time``, ``step``, ``dt``, ``next_output``, ``frame_index``,
  ``scheme`` and ``options``, the PETSc options of the run as JSON.

``-gsph_restart FILE`` continues from such a file: options not given on the
command line take the values stored in it, the output goes by default to the
file's directory, and a run of N steps equals, bit for bit, a run of N/2
steps restarted for N/2 more (serial).

:func:`load` checks the file before anything runs (every rank reads it
whole, so every rank refuses alike): the particle fields all of one length,
known kinds, unique ids, finite values, positive fluid densities and
masses, positions of the file's dimension, a finite integrator history; a
bad file is an :class:`~gsph.options.OptionError` naming the field and the
particle (its id and row in the file).
"""
from __future__ import annotations

import json
import os
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .options import OptionError
from .output import FORMAT, OUTPUT_FIELDS

#: options never carried over from the file: where to restart from and the
#: output directory (defaults to the file's directory), help
NOT_RESTORED = ("gsph_restart", "gsph_output_dir", "help", "h")


@dataclass
class RestartData:
    path: str
    case: str
    time: float
    step: int
    dt: float
    fluid: dict[str, np.ndarray]          # fluid rows, by id
    arrays: dict[str, np.ndarray] = field(default_factory=dict)
    attrs: dict[str, Any] = field(default_factory=dict)
    options: dict[str, str] = field(default_factory=dict)

    @property
    def directory(self) -> str:
        return os.path.dirname(os.path.abspath(self.path))

    def prefixed(self, prefix: str) -> dict[str, np.ndarray]:
        """Datasets under ``restart/<prefix>/`` (keys without the prefix)."""
        p = prefix.rstrip("/") + "/"
        return {k[len(p):]: v for k, v in self.arrays.items() if k.startswith(p)}


def _bad(path: str, why: str) -> OptionError:
    return OptionError(f"-gsph_restart {path!r}: {why}")


def load(path: str) -> RestartData:
    """Read and check a restart file; a clear :class:`OptionError` otherwise."""
    import h5py

    if not os.path.exists(path):
        raise _bad(path, "no such file")
    if os.path.isdir(path):
        raise _bad(path, "is a directory; give one particles_NNNN.h5 or checkpoint.h5")
    try:
        f = h5py.File(path, "r")
    except OSError:
        raise _bad(path, "not a gsph output file (not HDF5)") from None
    with f:
        if f.attrs.get("format") != FORMAT:
            raise _bad(path, f"not a gsph output file (no format attribute "
                             f"{FORMAT!r})")
        if "restart" not in f:
            raise _bad(path, "a gsph file without restart data (written by an "
                             "older version)")
        missing = [k for k in ("id", "kind", "position", "nodal_velocity",
                               "density", "mass") if k not in f]
        if missing:
            raise _bad(path, f"gsph file without the fields {missing}")
        _check_fields(path, f)
        kind = f["kind"][...].ravel()
        order = np.argsort(f["id"][...].ravel(), kind="stable")
        fl = order[kind[order] == 0]
        fluid = {k: np.asarray(f[k][...])[fl] for k in
                 ("id", "position", "nodal_velocity", "density", "mass")}
        fluid["density"] = fluid["density"].ravel()
        fluid["mass"] = fluid["mass"].ravel()
        if "fluid" in f:            # the material of each particle
            fluid["fluid"] = np.asarray(f["fluid"][...]).ravel()[fl]
        g = f["restart"]
        arrays: dict[str, np.ndarray] = {}
        g.visititems(lambda k, o: arrays.__setitem__(k, o[...])
                     if isinstance(o, h5py.Dataset) else None)
        attrs = dict(g.attrs)
        root = dict(f.attrs)
    try:
        opts = json.loads(attrs.get("options", "{}"))
    except ValueError:
        raise _bad(path, "unreadable stored options") from None
    for k in ("time", "step", "case"):
        if k not in root:
            raise _bad(path, f"gsph file without the attribute {k!r}")
    if not (np.isfinite(float(root["time"])) and float(root["time"]) >= 0
            and int(root["step"]) >= 0 and np.isfinite(float(root.get("dt", 0.0)))):
        raise _bad(path, f"time {root['time']}, step {root['step']} or dt "
                         f"{root.get('dt')} is not a finite, non-negative number")
    _check_history(path, arrays, fluid["id"])
    return RestartData(path=path, case=str(root["case"]), time=float(root["time"]),
                       step=int(root["step"]), dt=float(root.get("dt", 0.0)),
                       fluid=fluid, arrays=arrays, attrs=attrs, options=opts)


#: the kinds of particle a file may hold (gsph.particles: fluid, wall,
#: boundary node)
KINDS = {0: "fluid", 1: "wall", 2: "boundary node"}
#: the fluid particles' fields that must be positive
POSITIVE = ("density", "mass")
#: the integrator's history in the group ``restart``, which must be finite
#: (a case's own records may hold NaN: the cavity's rate before a whole
#: window, the dam break's wall height of an older file)
HISTORY = ("rates", "acceleration", "move_velocity", "ksp_guess")


def _particle(ids, row: int) -> str:
    return f"particle id {int(ids[row])} (row {row} of the file)"


def _check_fields(path: str, f) -> None:
    """The particle fields of an open file (module doc); the first fault
    found is raised, naming the field and the particle."""
    ids = np.asarray(f["id"][...]).ravel()
    n = len(ids)
    for k in OUTPUT_FIELDS:
        if k in f and (f[k].ndim == 0 or f[k].shape[0] != n):
            rows = f[k].shape[0] if f[k].ndim else "no"
            raise _bad(path, f"field {k!r} has {rows} rows, 'id' has {n}")
    dim = f["position"].shape[1] if f["position"].ndim == 2 else 0
    if dim not in (2, 3) or int(f.attrs.get("dim", dim)) != dim:
        raise _bad(path, f"positions of shape {f['position'].shape} in a file of "
                         f"dimension {f.attrs.get('dim')!r}; valid: (n, 2) or (n, 3)")
    kind = np.asarray(f["kind"][...]).ravel()
    unknown = np.flatnonzero(~np.isin(kind, list(KINDS)))
    if len(unknown):
        r = int(unknown[0])
        raise _bad(path, f"{_particle(ids, r)} has the unknown kind {int(kind[r])}; "
                         f"valid: " + ", ".join(f"{k} {v}" for k, v in KINDS.items()))
    order = np.argsort(ids, kind="stable")
    same = np.flatnonzero(ids[order][1:] == ids[order][:-1])
    if len(same):
        a, b = sorted((int(order[same[0]]), int(order[same[0] + 1])))
        raise _bad(path, f"particle id {int(ids[a])} appears twice (rows {a} and {b})")
    for k in OUTPUT_FIELDS:
        if k not in f or f[k].dtype.kind != "f":
            continue
        a = np.asarray(f[k][...]).reshape(n, -1)
        bad = np.flatnonzero(~np.isfinite(a).all(1))
        if len(bad):
            r = int(bad[0])
            more = f"; {len(bad)} particles have one" if len(bad) > 1 else ""
            raise _bad(path, f"{k} of {_particle(ids, r)} is not finite "
                             f"({_shown(a[r])}){more}")
        if k in POSITIVE:
            bad = np.flatnonzero((a[:, 0] <= 0) & (kind == 0))
            if len(bad):
                r = int(bad[0])
                raise _bad(path, f"{k} of fluid {_particle(ids, r)} is {a[r, 0]:g}; "
                                 f"valid: > 0")


def _shown(row) -> str:
    return ", ".join(f"{v:g}" for v in np.ravel(row))


def _check_history(path: str, arrays: dict, fluid_ids) -> None:
    """Finite integrator history in the group ``restart``: per fluid
    particle (rows in id order) or the packed rates (x, v, rho blocks)."""
    n = len(fluid_ids)
    for k in HISTORY:
        a = np.asarray(arrays.get(k, np.zeros(0)))
        if a.dtype.kind != "f" or np.isfinite(a).all():
            continue
        first = int(np.flatnonzero(~np.isfinite(a.ravel()))[0])
        where = f"entry {first}"
        if a.ndim == 2 and a.shape[0] == n:
            where = f"fluid particle id {int(fluid_ids[first // a.shape[1]])}"
        elif k == "rates" and n and a.size % n == 0:
            d = (a.size // n - 1) // 2         # x and v blocks of d, rho of 1 (gsph.state)
            r = (first % (d * n)) // d if first < 2 * d * n else first - 2 * d * n
            where = f"fluid particle id {int(fluid_ids[r])}"
        raise _bad(path, f"restart/{k} of {where} is not finite ({a.ravel()[first]:g})")


def restore_options(data: RestartData, db) -> list[str]:
    """Put the stored options that the command line does not give into the
    PETSc options database ``db``; returns their names."""
    put = []
    for k, v in data.options.items():
        if k in NOT_RESTORED or db.hasName(k):
            continue
        db.setValue(k, v)
        put.append(k)
    return put


def run_options(db) -> dict[str, str]:
    """The options of this run worth storing in its files."""
    return {k: v for k, v in db.getAll().items() if k not in NOT_RESTORED}


def check_against(data: RestartData, case, n_fluid: int) -> None:
    """The file must belong to this case set-up (with inflow or outflow:
    its fluid count must be the set-up's plus what entered minus what
    left, as the file records them)."""
    if data.case != case.name:
        raise _bad(data.path, f"belongs to case {data.case!r}, not to "
                              f"-gsph_case {case.name!r}")
    dim = data.fluid["position"].shape[1]
    if dim != case.dim:
        raise _bad(data.path, f"holds {dim}D positions, case {case.name!r} is "
                              f"{case.dim}D")
    n = len(data.fluid["id"])
    if getattr(case, "open", False):
        entered = int(data.attrs.get("n_injected", 0))
        left = int(data.attrs.get("n_removed", 0))
        if n != n_fluid + entered - left:
            raise _bad(data.path, f"holds {n} fluid particles but the case set-up "
                                  f"starts with {n_fluid}, and {entered} entered and "
                                  f"{left} left by the file's step (resolution or "
                                  f"geometry options differ from the run that wrote it)")
        return
    if n != n_fluid:
        raise _bad(data.path, f"holds {n} fluid particles but the case set-up "
                              f"has {n_fluid} (resolution or geometry options "
                              f"differ from the run that wrote it)")
