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
"""
from __future__ import annotations

import json
import os
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .options import OptionError
from .output import FORMAT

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
    return RestartData(path=path, case=str(root["case"]), time=float(root["time"]),
                       step=int(root["step"]), dt=float(root.get("dt", 0.0)),
                       fluid=fluid, arrays=arrays, attrs=attrs, options=opts)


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
