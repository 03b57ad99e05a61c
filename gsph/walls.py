"""Boundary (wall) particles: rows of points spaced a fraction (paper: one
third) of the fluid spacing, each with a unit normal pointing into the fluid
(method.md section 7).  They are not part of the fluid calculation.
Inlets and outlets (:class:`Inlet`, :class:`Outlet`) let fluid particles
enter and leave during a run (the mould's jet)."""
from __future__ import annotations

import numpy as np


def wall_polyline(points, spacing: float, normals_side: float = 1.0):
    """Wall particles along a polyline ``points`` (k x 2).

    Normals are the segment normals rotated +90 degrees from the segment
    direction times ``normals_side`` (so a polyline walked with the fluid on
    its left has ``normals_side=1``); interior vertices get the normalised
    mean of the two adjacent normals.  Returns (positions, normals)."""
    pts = np.asarray(points, dtype=float)
    xs, ns = [], []
    seg_normals = []
    for a, b in zip(pts[:-1], pts[1:]):
        d = b - a
        L = np.linalg.norm(d)
        t = d / L
        nrm = normals_side * np.array([-t[1], t[0]])
        seg_normals.append(nrm)
        m = max(1, int(round(L / spacing)))
        s = np.arange(m) / m             # excludes the segment end
        xs.append(a + s[:, None] * d)
        ns.append(np.repeat(nrm[None, :], m, axis=0))
    for i in range(1, len(seg_normals)):   # vertices between segments
        nv = seg_normals[i - 1] + seg_normals[i]
        nv /= np.linalg.norm(nv)
        ns[i][0] = nv
    # last vertex
    xs.append(pts[-1][None, :])
    ns.append(seg_normals[-1][None, :])
    return np.concatenate(xs), np.concatenate(ns)


def polyline_facets(points, normals_side: float = 1.0):
    """The segments of a polyline ``points`` (k x 2) as wall facets
    (gsph.wall_facets): (vertices (k - 1, 2, 2), normals (k - 1, 2)), the
    normals as :func:`wall_polyline`'s."""
    pts = np.asarray(points, dtype=float)
    d = pts[1:] - pts[:-1]
    t = d / np.linalg.norm(d, axis=1)[:, None]
    return (np.stack([pts[:-1], pts[1:]], axis=1),
            normals_side * np.column_stack([-t[:, 1], t[:, 0]]))


def tank_facets(length: float, height: float):
    """The three walls of :func:`tank` as facets."""
    return polyline_facets([(0.0, height), (0.0, 0.0), (length, 0.0), (length, height)])


def tank(length: float, height: float, spacing: float):
    """Open-top rectangular tank: left wall x=0, bottom y=0, right wall
    x=length, each up to ``height``; normals point inwards."""
    return wall_polyline([(0.0, height), (0.0, 0.0), (length, 0.0),
                          (length, height)], spacing, normals_side=1.0)


def tank_mirror_nodes(length: float, height: float, dx: float, inset: float,
                      reach: float):
    """Boundary nodes beyond the three walls of :func:`tank`: a lattice of
    spacing dx continuing the fluid's, behind the *integration boundary* of
    the fluid (the edge of the particles' cells, ``inset`` inside each wall),
    ``reach`` deep plus one row; with their mirror points (the reflection
    across that boundary; through its corner for the corner nodes) and their
    wall normals (two for corner nodes, else one and a zero).  Returns
    (nodes, mirrors, normals (n x 2 x 2))."""
    rows = int(np.ceil(reach / dx)) + 1
    depth = dx * (np.arange(rows) + 0.5)          # behind the boundary line
    lo, hi = inset, length - inset                # boundary lines x = lo, hi; y = lo
    along_x = np.arange(lo + 0.5 * dx, hi - 0.5 * dx + 1e-9 * dx, dx)
    along_y = np.arange(lo + 0.5 * dx, height + 1e-9 * dx, dx)
    nodes, mirrors, normals = [], [], []
    zero = np.zeros(2)

    def add(pts, mir, n1, n2=zero):
        nodes.append(pts)
        mirrors.append(mir)
        normals.append(np.repeat(np.stack([n1, n2])[None], len(pts), axis=0))

    X, D = np.meshgrid(along_x, depth, indexing="ij")
    b = np.column_stack([X.ravel(), lo - D.ravel()])                  # bottom
    add(b, np.column_stack([b[:, 0], 2 * lo - b[:, 1]]), np.array([0.0, 1.0]))
    Y, D = np.meshgrid(along_y, depth, indexing="ij")
    lft = np.column_stack([lo - D.ravel(), Y.ravel()])                # left
    add(lft, np.column_stack([2 * lo - lft[:, 0], lft[:, 1]]), np.array([1.0, 0.0]))
    rgt = np.column_stack([hi + D.ravel(), Y.ravel()])                # right
    add(rgt, np.column_stack([2 * hi - rgt[:, 0], rgt[:, 1]]), np.array([-1.0, 0.0]))
    D1, D2 = np.meshgrid(depth, depth, indexing="ij")
    cl = np.column_stack([lo - D1.ravel(), lo - D2.ravel()])          # corners
    add(cl, 2 * lo - cl, np.array([1.0, 0.0]), np.array([0.0, 1.0]))
    cr = np.column_stack([hi + D1.ravel(), lo - D2.ravel()])
    add(cr, np.column_stack([2 * hi - cr[:, 0], 2 * lo - cr[:, 1]]),
        np.array([-1.0, 0.0]), np.array([0.0, 1.0]))
    return np.concatenate(nodes), np.concatenate(mirrors), np.concatenate(normals)


def tank_mirror_planes(length: float, height: float, inset: float) -> list:
    """The mirror lines of :func:`tank_mirror_nodes` (left, bottom, right:
    the fluid's integration boundary ``inset`` inside each wall) as
    (point, normal into the fluid, extent along the tangent); the corners
    are the pairs (0, 1) and (2, 1)."""
    return [((inset, 0.0), (1.0, 0.0), (0.0, height)),
            ((0.0, inset), (0.0, 1.0), (-length, 0.0)),
            ((length - inset, 0.0), (-1.0, 0.0), (-height, 0.0))]


def tank_boundary_nodes(length: float, height: float, dx: float, gap: float,
                        hdx: float) -> dict:
    """Everything a tank case hands to :class:`gsph.case.CaseSetup` for
    ``-gsph_wall_nodes``: the boundary nodes and mirror points of
    :func:`tank_mirror_nodes`, their normals, the mirror lines of
    :func:`tank_mirror_planes` and their corners, for fluid whose first
    particles sit ``gap`` from the walls (the integration boundary is then
    ``gap - dx/2`` inside each wall) and a kernel support of ``2 hdx dx``."""
    inset = gap - 0.5 * dx
    nodes, mirrors, normals = tank_mirror_nodes(length, height, dx, inset, 2.0 * hdx * dx)
    return {"fixed_position": nodes, "fixed_mirror": mirrors, "fixed_normals": normals,
            "mirror_planes": tank_mirror_planes(length, height, inset),
            "mirror_corners": [(0, 1), (2, 1)]}


def arc(center, radius: float, theta0: float, theta1: float, spacing: float,
        inward: bool = True):
    """Wall particles on the circular arc from angle ``theta0`` to
    ``theta1`` (radians, either direction; both ends included) spaced about
    ``spacing`` along it, with radial normals: towards the centre
    (``inward``, the fluid inside the circle: a mould) or away from it (the
    fluid outside: a core).  Returns (positions, normals)."""
    c = np.asarray(center, dtype=float)
    m = max(1, int(round(abs(theta1 - theta0) * radius / spacing)))
    th = theta0 + (theta1 - theta0) * np.arange(m + 1) / m
    if abs(abs(theta1 - theta0) - 2.0 * np.pi) < 1e-12:
        th = th[:-1]                     # a full circle: the end is the start
    radial = np.column_stack([np.cos(th), np.sin(th)])
    return c + radius * radial, (-radial if inward else radial)


class Inlet:
    """An inflow boundary: fluid particles enter at the prescribed velocity
    U across a line, one row (the positions ``row``, spacing dx across the
    inlet) every dx/|U| of time from ``t0``; a row due at t_k and added at
    the end of the step that passes t_k is placed at ``row + U (t - t_k)``,
    where it would be had it entered on time, so the rows stay dx apart
    and the inflow is exactly rho0 |U| (width) per unit time.

    The particles within ``depth`` (at least a kernel support) of the line
    form the inlet's buffer: their velocity parameters are prescribed,
    v = U with no acceleration, so the fluid downstream sees a full support
    of particles moving at U whatever its pressure (a velocity inlet; the
    densities follow continuity (70))."""

    def __init__(self, row, velocity, dx: float, density: float, mass: float,
                 depth: float, t0: float = 0.0, fluid_id: int = 0):
        self.row = np.asarray(row, dtype=float).reshape(-1, 2)
        self.velocity = np.asarray(velocity, dtype=float).reshape(2)
        speed = float(np.hypot(*self.velocity))
        if speed <= 0.0:
            raise ValueError("an inlet needs a non-zero velocity")
        self.direction = self.velocity / speed
        self.tangent = np.array([-self.direction[1], self.direction[0]])
        self.period = dx / speed
        self.dx, self.density, self.mass = dx, density, mass
        self.depth, self.t0, self.fluid_id = depth, t0, fluid_id
        self.rows = 0                   # rows added since t0
        self.origin = self.row.mean(0)
        across = (self.row - self.origin) @ self.tangent
        self.half_width = float(np.abs(across).max(initial=0.0)) + 0.5 * dx

    def initial(self, n_rows: int) -> np.ndarray:
        """The rows already in at t0: ``n_rows`` rows dx apart downstream of
        the line (the first on it), the last row first due at t0 + dx/|U|."""
        k = np.arange(n_rows)
        return (self.row[None, :, :] + (k * self.dx)[:, None, None]
                * self.direction).reshape(-1, 2)

    def in_buffer(self, x: np.ndarray) -> np.ndarray:
        """The particles of the buffer (within ``depth`` downstream of the
        line and across the inlet's width)."""
        d = np.asarray(x, dtype=float) - self.origin
        along, across = d @ self.direction, d @ self.tangent
        return ((along > -0.5 * self.dx) & (along < self.depth)
                & (np.abs(across) < self.half_width))

    def due(self, t: float) -> dict | None:
        """The particles due by time ``t`` that have not entered yet
        (positions, velocity parameters, densities, masses, fluid ids), or
        None; they count as entered from here on."""
        k = int(np.floor((t - self.t0) / self.period + 1e-9))
        if k <= self.rows:
            return None
        ks = np.arange(self.rows + 1, k + 1)
        lag = t - (self.t0 + ks * self.period)         # >= 0: time since due
        pos = (self.row[None, :, :] + (lag[:, None, None] * self.velocity)
               ).reshape(-1, 2)
        self.rows = k
        n = len(pos)
        return {"position": pos, "velocity": np.repeat(self.velocity[None], n, axis=0),
                "density": np.full(n, self.density), "mass": np.full(n, self.mass),
                "fluid": np.full(n, self.fluid_id, dtype=int)}

    def state(self) -> dict:
        return {"rows": np.array(self.rows)}

    def load_state(self, d: dict) -> None:
        if "rows" in d:
            self.rows = int(d["rows"])


class Outlet:
    """An outflow boundary: the fluid particles past the line through
    ``point`` (outward unit normal ``normal``), within ``half_width`` of
    ``point`` along the line if given, leave the run after the step that
    took them there (removed and counted, never silently lost)."""

    def __init__(self, point, normal, half_width: float | None = None):
        self.point = np.asarray(point, dtype=float).reshape(2)
        n = np.asarray(normal, dtype=float).reshape(2)
        self.normal = n / np.hypot(*n)
        self.half_width = half_width

    def leaving(self, x: np.ndarray) -> np.ndarray:
        d = np.asarray(x, dtype=float) - self.point
        out = d @ self.normal > 0.0
        if self.half_width is not None:
            t = np.array([-self.normal[1], self.normal[0]])
            out &= np.abs(d @ t) < self.half_width
        return out
