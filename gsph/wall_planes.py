"""Lennard-Jones walls computed from the walls' planes (``-gsph_wall_model planes``).

The paper's walls are rows of particles at a spacing ``ds`` (one third of
the fluid's), each pushing a fluid particle within ``r0`` by (111)-(113).
A plane of such particles pushes, on average over where the fluid particle
stands against it, by their sum over the plane,

    G(z) = (1/ds^2) int_plane g(r) dA = (2 pi A r0 / ds^2) (u - 1)^2 (u + 2) / 3,

``u = r0/z``, with ``g(r) = (A/r) [(r0/r)^4 - (r0/r)^2]`` (113) along the
wall's normal and ``dA = 2 pi r dr`` over the disc where ``r < r0``.  The
model computes ``G`` from each particle's distance to each plane: the
walls need no particles (a 3D box tank at the paper's spacing has 9 per
dx^2 of wall, 287,580 beside the default 3D dam break's 15,200 fluid
particles), the force has no corrugation, and the reaction of each contact
lies at its foot on the plane (the wall loads, :mod:`gsph.wall_loads`).

The planes are rectangles whose normals are coordinate axes (a box tank's
walls).  They do not move, have no friction and are not periodic: cases
with moving walls, ``-gsph_wall_friction`` or periodic sides keep the
particles (:func:`check`).
"""
from __future__ import annotations

import math

import numpy as np

from .lennard_jones import plane_forces
from .wallset import SurfaceWalls


def corners(plane) -> np.ndarray:
    """The four corners (4, 3) of a wall plane ``(point, normal, ranges)``
    (:attr:`gsph.case.CaseSetup.wall_planes`), in order around it."""
    p0, nrm, ranges = plane
    a, b = (k for k in range(len(nrm)) if abs(nrm[k]) < 0.5)
    (lo_a, hi_a), (lo_b, hi_b) = ranges
    out = np.repeat(np.asarray(p0, dtype=float)[None], 4, axis=0)
    out[:, a] = (lo_a, hi_a, hi_a, lo_a)
    out[:, b] = (lo_b, lo_b, hi_b, hi_b)
    return out


def check(case, opts: dict) -> str | None:
    """Why the planes cannot serve this case, or None."""
    if not case.wall_planes:
        return "it gives no wall planes (3D box tanks do)"
    if opts["wall_friction"] > 0.0:
        return f"-gsph_wall_friction {opts['wall_friction']:g} needs wall particles"
    if any(b is not None for b in case.periodic):
        return "periodic sides need wall particles (their images)"
    if case.wall_velocity is not None:
        return "moving walls need wall particles"
    return None


def triangles(planes) -> np.ndarray:
    """The rectangles of wall planes as two triangles each (m, 3, 3)."""
    return np.array([corners(p)[list(t)] for p in planes for t in ((0, 1, 2), (0, 2, 3))])


class PlaneWalls(SurfaceWalls):
    """Walls that are planes (:class:`gsph.wallset.SurfaceWalls`)."""

    model = "planes"              # -gsph_wall_model (summary.json, the walls' file)

    def __init__(self, case, cfg, opts: dict):
        d = cfg.dim
        if d != 3:
            raise ValueError("wall planes: 3D only (2D walls keep the paper's particles)")
        super().__init__(case, cfg, opts)
        self.planes = list(case.wall_planes)
        self.p0 = np.array([p[0] for p in self.planes], dtype=float).reshape(-1, d)
        self.nrm = np.array([p[1] for p in self.planes], dtype=float).reshape(-1, d)
        axis = np.argmax(np.abs(self.nrm), axis=1)
        if not np.allclose(np.abs(self.nrm).max(axis=1), 1.0):
            raise ValueError("wall planes: their normals must be coordinate axes")
        self.axes = np.array([[a for a in range(d) if a != k] for k in axis], dtype=np.int64)
        ext = np.array([p[2] for p in self.planes], dtype=float).reshape(-1, d - 1, 2)
        self.lo, self.hi = np.ascontiguousarray(ext[:, :, 0]), np.ascontiguousarray(ext[:, :, 1])
        self.G0 = 2.0 * math.pi * self.A * self.r0 / self.ds ** (d - 1)
        #: the rectangles as triangles (the picture's outline)
        self.vertices = triangles(self.planes)

    def _forces(self, x, v, mass):
        return plane_forces(np.ascontiguousarray(x), np.ascontiguousarray(v),
                            np.ascontiguousarray(mass, dtype=float), self.p0, self.nrm,
                            self.lo, self.hi, self.axes, self.r0, self.G0, self.switch)

    def _pushes(self, x, v, mass):
        return self._forces(x, v, mass)[:2]

    def nearest_within(self, x, reach: float):
        """The planes' normals and, per point of ``x``, the nearest plane
        closer than ``reach`` whose rectangle holds its foot (-1: none)."""
        x = np.asarray(x)
        best = np.full(len(x), np.inf)
        idx = np.full(len(x), -1, dtype=np.int64)
        for k in range(len(self.planes)):
            z = (x - self.p0[k]) @ self.nrm[k]
            ok = (z > 0.0) & (z < reach) & (z < best)
            for t in range(self.dim - 1):
                a = self.axes[k, t]
                ok &= (x[:, a] >= self.lo[k, t]) & (x[:, a] <= self.hi[k, t])
            best[ok], idx[ok] = z[ok], k
        return self.nrm, idx

    def contact_loads(self, x, vmove, mass):
        """The contacts' loads on the fluid: their feet on the planes, the
        forces and the planes' indices."""
        _, _, mag = self._forces(x, vmove, mass)
        j, k = np.nonzero(mag)
        z = ((x[j] - self.p0[k]) * self.nrm[k]).sum(axis=1)
        foot = x[j] - z[:, None] * self.nrm[k]
        return foot, mag[j, k][:, None] * self.nrm[k], k

    def vtk(self, path: str) -> None:
        """The planes as a legacy VTK polydata file of quadrilaterals (for
        ParaView, beside ``particles.xdmf``)."""
        pts = np.concatenate([corners(p) for p in self.planes])
        m = len(self.planes)
        with open(path, "w") as f:
            f.write("# vtk DataFile Version 3.0\ngsph wall planes\nASCII\n"
                    "DATASET POLYDATA\n")
            f.write(f"POINTS {4 * m} double\n")
            f.writelines(f"{p[0]:.17g} {p[1]:.17g} {p[2]:.17g}\n" for p in pts)
            f.write(f"POLYGONS {m} {5 * m}\n")
            f.writelines(f"4 {4 * k} {4 * k + 1} {4 * k + 2} {4 * k + 3}\n" for k in range(m))
