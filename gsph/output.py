"""Output: one HDF5 file of all particle fields per output time, an XDMF
sidecar that ParaView opens as a time series, ``summary.json`` and a PNG of
the last frame.

HDF5 layout (stable; users' scripts read it): one dataset per field at the
root, one row per particle ordered by global id -- ``id``, ``position``
(n x dim), ``velocity`` (interpolated v^), ``nodal_velocity`` (v),
``density``, ``pressure``, ``mass``, ``volume``, ``fluid``, ``kind``
(0 fluid, 1 wall, 2 fixed or mirror boundary node), ``normal``,
``mls_fallback`` (1 where linear MLS fell back to Shepard) -- and root
attributes ``time``, ``step``, ``dt`` (plus ``case``, ``dim``, ``format``).  A group ``restart`` holds
what a restart needs beyond the fields (integrator history, output
bookkeeping, the options of the run; see ``Simulation.restart_data``).
Files are written to a temporary name and renamed, so a killed run never
leaves a truncated file.
"""
from __future__ import annotations

import json
import os
from typing import Any

import h5py
import numpy as np

FORMAT = "gsph-particles-1"
OUTPUT_FIELDS = ("id", "position", "velocity", "nodal_velocity", "density",
                 "pressure", "mass", "volume", "fluid", "kind", "normal", "mls_fallback")


def _rank() -> int:
    from petsc4py import PETSc
    return PETSc.COMM_WORLD.getRank()


def _atomic_path(path: str) -> str:
    d, b = os.path.split(path)
    return os.path.join(d, f".{b}.tmp")


def write_particles(path: str, fields: dict[str, np.ndarray],
                    attrs: dict[str, Any],
                    groups: dict[str, tuple[dict[str, np.ndarray], dict[str, Any]]]
                    | None = None, comm=None) -> None:
    """Write one output file.  ``fields`` must hold every name of
    :data:`OUTPUT_FIELDS`; rows are sorted by ``id``.  ``groups`` maps a
    group name to (datasets, attributes), written as they are.

    With an mpi4py ``comm`` of several ranks (collective): ``fields`` are
    this rank's rows; they are redistributed so that each rank holds one
    contiguous block of ids, and each rank writes its block of every
    dataset into one file opened with the ``mpio`` driver.  ``groups`` and
    ``attrs`` must be the same on every rank (rank 0 writes the groups'
    data).  The file is the same as a serial run's."""
    if comm is not None and comm.Get_size() > 1:
        _write_particles_mpi(path, fields, attrs, groups or {}, comm)
        return
    order = np.argsort(fields["id"], kind="stable")
    tmp = _atomic_path(path)
    with h5py.File(tmp, "w") as f:
        for name in OUTPUT_FIELDS:
            f.create_dataset(name, data=np.asarray(fields[name])[order])
        for k, v in attrs.items():
            f.attrs[k] = v
        f.attrs["format"] = FORMAT
        for gname, (data, gattrs) in (groups or {}).items():
            g = f.create_group(gname)
            for k, v in data.items():
                g.create_dataset(k, data=v)
            for k, v in gattrs.items():
                g.attrs[k] = v
    os.replace(tmp, path)


def _write_particles_mpi(path, fields, attrs, groups, comm) -> None:
    from .parallel import by_id_blocks
    n_total = comm.allreduce(len(fields["id"]))
    start, _, rows = by_id_blocks(comm, fields["id"],
                                  {k: np.asarray(fields[k]) for k in OUTPUT_FIELDS}, n_total)
    tmp = _atomic_path(path)
    with h5py.File(tmp, "w", driver="mpio", comm=comm) as f:
        for name in OUTPUT_FIELDS:          # collective creation, own block
            a = rows[name]
            d = f.create_dataset(name, shape=(n_total,) + a.shape[1:], dtype=a.dtype)
            if len(a):
                d[start:start + len(a)] = a
        for k, v in attrs.items():
            f.attrs[k] = v
        f.attrs["format"] = FORMAT
        for gname, (data, gattrs) in groups.items():
            g = f.create_group(gname)
            for k, v in data.items():
                v = np.asarray(v)
                d = g.create_dataset(k, shape=v.shape, dtype=v.dtype)
                if comm.Get_rank() == 0 and v.size:
                    d[...] = v
            for k, v in gattrs.items():
                g.attrs[k] = v
    comm.Barrier()
    if comm.Get_rank() == 0:
        os.replace(tmp, path)
    comm.Barrier()


def read_particles(path: str) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
    """Read the fields and root attributes of a file written by
    :func:`write_particles`."""
    with h5py.File(path, "r") as f:
        data = {k: f[k][...] for k in f.keys() if isinstance(f[k], h5py.Dataset)}
        attrs = dict(f.attrs)
    return data, attrs


def read_group(path: str, name: str) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
    """Datasets (recursively, keys joined by '/') and attributes of a group."""
    with h5py.File(path, "r") as f:
        g = f[name]
        data: dict[str, np.ndarray] = {}
        g.visititems(lambda k, o: data.__setitem__(k, o[...])
                     if isinstance(o, h5py.Dataset) else None)
        return data, dict(g.attrs)


def write_xdmf(path: str, frames: list[tuple[float, str, int]], dim: int) -> None:
    """XDMF 3 temporal collection; ``frames`` are (time, h5 basename, n)."""
    geo = "XYZ"[:dim]
    out = ['<?xml version="1.0" ?>',
           '<Xdmf Version="3.0">', ' <Domain>',
           '  <Grid Name="particles" GridType="Collection" CollectionType="Temporal">']
    scal = ("density", "pressure", "mass", "volume", "fluid", "kind", "id", "mls_fallback")
    vec = ("velocity", "nodal_velocity")
    for t, h5, n in frames:
        out.append(f'   <Grid Name="t{t:.9g}" GridType="Uniform">')
        out.append(f'    <Time Value="{t:.12g}"/>')
        out.append(f'    <Topology TopologyType="Polyvertex" NumberOfElements="{n}"/>')
        out.append(f'    <Geometry GeometryType="{geo}">')
        out.append(f'     <DataItem Dimensions="{n} {dim}" NumberType="Float" '
                   f'Precision="8" Format="HDF">{h5}:/position</DataItem>')
        out.append('    </Geometry>')
        for name in scal:
            nt = "Int" if name in ("fluid", "kind", "id", "mls_fallback") else "Float"
            prec = 4 if nt == "Int" else 8
            out.append(f'    <Attribute Name="{name}" AttributeType="Scalar" Center="Node">')
            out.append(f'     <DataItem Dimensions="{n}" NumberType="{nt}" '
                       f'Precision="{prec}" Format="HDF">{h5}:/{name}</DataItem>')
            out.append('    </Attribute>')
        for name in vec:
            out.append(f'    <Attribute Name="{name}" AttributeType="Vector" Center="Node">')
            out.append(f'     <DataItem Dimensions="{n} {dim}" NumberType="Float" '
                       f'Precision="8" Format="HDF">{h5}:/{name}</DataItem>')
            out.append('    </Attribute>')
        out.append('   </Grid>')
    out += ['  </Grid>', ' </Domain>', '</Xdmf>', '']
    tmp = _atomic_path(path)
    with open(tmp, "w") as f:
        f.write("\n".join(out))
    os.replace(tmp, path)


def write_json(path: str, data: dict[str, Any]) -> None:
    tmp = _atomic_path(path)
    with open(tmp, "w") as f:
        json.dump(data, f, indent=2, sort_keys=True, default=_jsonable)
        f.write("\n")
    os.replace(tmp, path)


def _jsonable(o):
    if isinstance(o, np.generic):
        return o.item()
    if isinstance(o, np.ndarray):
        return o.tolist()
    raise TypeError(type(o))


def write_csv(path: str, header: list[str], rows) -> None:
    """A CSV table (atomic; under MPI the rows are the same on every rank
    and rank 0 writes them)."""
    if _rank() != 0:
        return
    tmp = _atomic_path(path)
    with open(tmp, "w") as f:
        f.write(",".join(header) + "\n")
        for r in rows:
            f.write(",".join(f"{v:.15g}" for v in r) + "\n")
    os.replace(tmp, path)


def _plane(x, fl, kind, title, facets):
    """A 2D run's positions and wall segments as they are (x right, y up)."""
    return x, fl, kind, "y", title, facets


def _middle_slice(x, fl, kind, title, facets):
    """A 3D run's slice through the middle of the fluid in y, a tenth of
    its width thick, seen along y (x right, z up), and the wall triangles
    cut by its middle plane."""
    xf = x[fl]
    lo, hi = (xf[:, 1].min(), xf[:, 1].max()) if len(xf) else (0.0, 0.0)
    near = np.abs(x[:, 1] - 0.5 * (lo + hi)) <= 0.05 * (hi - lo) + 1e-12 * (1 + abs(hi))
    cut = None if facets is None else slice_segments(facets, 0.5 * (lo + hi))
    return (x[:, [0, 2]], fl & near, np.where(near, kind, -1), "z",
            f"{title}  slice y = {0.5 * (lo + hi):.4g} m", cut)


_VIEWS = {2: _plane, 3: _middle_slice}


def slice_segments(tris, y: float) -> np.ndarray:
    """The segments (k, 2, 2) in (x, z) where the plane of height ``y``
    cuts the triangles ``tris`` (m, 3, 3)."""
    out = []
    for t in np.asarray(tris, dtype=float):
        d = t[:, 1] - y
        pts = [t[a] + d[a] / (d[a] - d[b]) * (t[b] - t[a])
               for a, b in ((0, 1), (1, 2), (2, 0)) if (d[a] < 0.0) != (d[b] < 0.0)]
        if len(pts) == 2:
            out.append([pts[0][[0, 2]], pts[1][[0, 2]]])
    return np.array(out).reshape(-1, 2, 2)


def write_png(path: str, fields: dict[str, np.ndarray], time: float,
              title: str = "", color_by: str = "pressure", facets=None) -> None:
    """Scatter plot of the fluid coloured by pressure (or by fluid id),
    walls in black (wall particles, or the wall ``facets`` (m, dim, dim) as
    lines); in 3D the slice through the middle of the fluid in y, a tenth
    of its width thick, seen along y (x right, z up), the facets cut by its
    middle plane."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    x = fields["position"]
    kind = fields["kind"]
    fl = kind == 0
    x, fl, kind, vertical, title, facets = _VIEWS[x.shape[1]](x, fl, kind, title, facets)
    fig, ax = plt.subplots(figsize=(8, 5), dpi=100)
    n = max(1, int(fl.sum()))
    size = max(0.5, min(20.0, 2.0e4 / n))
    walls = kind == 1
    if color_by == "fluid":
        fid = np.asarray(fields["fluid"]).ravel()[fl]
        sc = ax.scatter(x[fl, 0], x[fl, 1], c=fid, s=size, cmap="coolwarm",
                        vmin=0, vmax=max(1, int(fid.max(initial=0))), linewidths=0)
        label = "fluid id"
    else:
        sc = ax.scatter(x[fl, 0], x[fl, 1], c=fields["pressure"][fl], s=size,
                        cmap="viridis", linewidths=0)
        label = "pressure [Pa]"
    ax.scatter(x[walls, 0], x[walls, 1], c="k", s=max(0.2, size / 4), linewidths=0)
    if facets is not None and len(facets):
        from matplotlib.collections import LineCollection
        ax.add_collection(LineCollection(np.asarray(facets)[:, :, :2], colors="k",
                                         linewidths=1.0))
        ax.autoscale_view()
    fig.colorbar(sc, ax=ax, label=label)
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel(f"{vertical} [m]")
    ax.set_title(f"{title}  t = {time:.4g} s")
    fig.tight_layout()
    tmp = _atomic_path(path) + ".png"
    fig.savefig(tmp)
    plt.close(fig)
    os.replace(tmp, path)


def write_facets_vtk(path: str, vertices) -> None:
    """Facets (m, dim, dim) as a legacy VTK polydata file: triangles, or
    lines in 2D (for ParaView, beside ``particles.xdmf``)."""
    v = np.asarray(vertices, dtype=float)
    m, d = len(v), v.shape[-1]
    pts = v.reshape(-1, d)
    if d == 2:
        pts = np.column_stack([pts, np.zeros(len(pts))])
    kind = "LINES" if d == 2 else "POLYGONS"
    with open(path, "w") as f:
        f.write("# vtk DataFile Version 3.0\ngsph wall facets\nASCII\nDATASET POLYDATA\n")
        f.write(f"POINTS {d * m} double\n")
        f.writelines(f"{p[0]:.17g} {p[1]:.17g} {p[2]:.17g}\n" for p in pts)
        f.write(f"{kind} {m} {(d + 1) * m}\n")
        f.writelines(f"{d} " + " ".join(str(d * k + i) for i in range(d)) + "\n"
                     for k in range(m))
