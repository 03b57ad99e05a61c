"""What a case hands to the solver: geometry, initial fields, parameters and
its own figures for ``summary.json``.  Case modules live in ``cases/``."""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Callable

import numpy as np


@dataclass
class CaseSetup:
    name: str
    dx: float                      # fluid particle spacing
    rho0: float                    # reference density (64)
    c0: float                      # numerical sound speed
    mu: float                      # dynamic viscosity
    gravity: tuple                 # body force per unit mass (68), dim components
    end_time: float
    output_every: float
    fluid_position: np.ndarray     # (n, dim)
    fluid_velocity: np.ndarray     # (n, dim): the initial *interpolated* velocity v^0 (99)
    fluid_density: np.ndarray      # (n,)
    fluid_mass: np.ndarray         # (n,)
    #: several fluids: each particle's fluid id, indexing ``materials``
    #: (dicts with ``name``, ``rho0``, ``mu``); None: one fluid (rho0, mu)
    fluid_id: np.ndarray | None = None
    materials: list | None = None
    wall_position: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))
    wall_normal: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))
    #: prescribed wall velocities (moving walls: x_w(t) = x_w(0) + v_w t)
    wall_velocity: np.ndarray | None = None
    #: fixed boundary nodes: nodes of the approximation beyond a no-slip wall
    #: whose velocity parameters are prescribed (``fixed_velocity``, default 0;
    #: for mirror nodes the velocity v_w of their wall, which does not move)
    fixed_position: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))
    fixed_velocity: np.ndarray | None = None
    #: mirror points (the reflection of each fixed node across its wall):
    #: the node's parameter is then 2 v_wall - v^(mirror), a no-slip wall
    fixed_mirror: np.ndarray | None = None
    #: the (up to dim, else zero) wall normals of each mirror node, (n, dim, dim)
    fixed_normals: np.ndarray | None = None
    #: mirror lines (planes in 3D) of the boundary nodes' walls, (point,
    #: normal into the fluid, extent or None: (t0, t1) along the tangent
    #: (-n_y, n_x); in 3D two such ranges of the coordinates other than the
    #: normal's), and the pairs (edges, 2D corners) and triples (box
    #: corners) of them that meet (gsph.boundary.BoundaryNodes.mirror_points)
    mirror_planes: list = field(default_factory=list)
    mirror_corners: list = field(default_factory=list)
    #: the walls as planes for ``-gsph_wall_model planes`` (3D box tanks,
    #: gsph.wall_planes): (point, normal into the fluid (a coordinate
    #: axis), the (lo, hi) ranges of the two other coordinates, in order)
    wall_planes: list = field(default_factory=list)
    #: the walls as flat facets for ``-gsph_wall_model facets``
    #: (gsph.wall_facets): (vertices (m, dim, dim): triangles in 3D, segments
    #: in 2D; their unit normals into the fluid (m, dim)), or None
    wall_facets: tuple | None = None
    #: walls of any angle: ``keep(g, chains) -> weights`` in [0, 1] of the
    #: reflections ``g``, stacked, across the planes of each ``(chain,
    #: count)`` of ``chains`` in turn (each point behind the walls mirrored
    #: once; gsph.facets, gsph.facets3d); None: all 1
    mirror_keep: Callable | None = None
    #: the case's treatment of its boundary nodes: none, noslip, freeslip
    wall_nodes: str = "none"
    height_scale: float = 1.0      # a fluid height for defaults (wall constant)
    #: called after every step with the simulation; may record figures
    on_step: Callable[[Any], None] | None = None
    #: returns the case's own figures for summary.json
    summary: Callable[[Any], dict] | None = None
    #: called when outputs are written (e.g. to flush a CSV)
    on_output: Callable[[Any], None] | None = None
    #: called after each output (after on_output); True ends the run there
    #: as at its end time, with the same final output and summary (a steady state)
    stop: Callable[[Any], bool] | None = None
    info: dict = field(default_factory=dict)
    #: (xmin, xmax, ymin, ymax[, zmin, zmax]): a particle outside stops the run as diverged
    #: (None: the initial particles' box enlarged by its size on every side)
    domain: tuple[float, float, float, float] | None = None
    #: background pressure added to the Tait pressure in the stress (64)
    #: (Pa; closed or periodic domains: it keeps the pressure positive)
    background_pressure: float = 0.0
    #: explicit output times (the paper's frames) instead of output_every
    output_times: list | None = None
    #: a PNG of every output frame, fluids coloured by fluid id
    png_frames: bool = False
    #: periodic directions: ((x0, x1) or None, (y0, y1) or None)
    periodic: tuple = (None, None)
    #: the case's own records for a restart file, and their restoration
    state: Callable[[], dict] | None = None
    load_state: Callable[[dict], None] | None = None
    #: inflow and outflow (gsph.walls.Inlet, gsph.walls.Outlet): fluid
    #: particles enter and leave after the steps, the swarm grows and
    #: shrinks (serial, nodal quadrature)
    inlets: list = field(default_factory=list)
    outlets: list = field(default_factory=list)
    #: the space dimension, 2 or 3 (the columns of every position array)
    dimension: int = 2

    @property
    def open(self) -> bool:
        """Whether fluid particles enter or leave during the run."""
        return bool(self.inlets or self.outlets)

    @property
    def dim(self) -> int:
        return self.dimension


class GeometryError(ValueError):
    """A case's geometry that cannot serve (gsph.geometry, gsph.case_api):
    one line naming the part, the value and why; the driver prefixes a
    case file's path."""


def lattice(x0, x1, y0, y1, dx):
    """Square lattice of spacing dx filling [x0,x1] x [y0,y1], points at
    half a spacing from the edges."""
    nx = max(1, int(round((x1 - x0) / dx)))
    ny = max(1, int(round((y1 - y0) / dx)))
    xs = x0 + (np.arange(nx) + 0.5) * dx
    ys = y0 + (np.arange(ny) + 0.5) * dx
    X, Y = np.meshgrid(xs, ys, indexing="ij")
    return np.column_stack([X.ravel(), Y.ravel()])


def wall_gap(opts: dict, dx: float) -> float:
    """Distance from a wall to the first fluid particle centres: the
    Lennard-Jones cut-off r0 = wall_r0 * h (113), where the wall force is
    zero, but at least half a spacing."""
    return max(0.5 * dx, opts["wall_r0"] * opts["hdx"] * dx)


# ------------------------------------------------ particle counts, unbuilt
# Each case module's ``particle_count(opts)`` gives the particles and nodes
# of its ``setup(opts)`` from these, without allocating any of them: the
# driver's memory check (solvers/limits.py) runs before the set-up.
def lattice_count(x0, x1, y0, y1, dx) -> int:
    """The number of points of :func:`lattice`."""
    return max(1, int(round((x1 - x0) / dx))) * max(1, int(round((y1 - y0) / dx)))


def polyline_count(lengths, spacing: float) -> int:
    """The wall particles of :func:`gsph.walls.wall_polyline` along
    segments of ``lengths``."""
    return sum(max(1, int(round(length / spacing))) for length in lengths) + 1


def tank_count(length: float, height: float, spacing: float) -> int:
    """The wall particles of :func:`gsph.walls.tank`."""
    return polyline_count((height, length, height), spacing)


def tank_nodes_count(length: float, height: float, dx: float, gap: float,
                     hdx: float) -> int:
    """The boundary nodes of :func:`gsph.walls.tank_boundary_nodes` (to a
    row or so)."""
    rows = int(math.ceil(2.0 * hdx)) + 1
    inset = gap - 0.5 * dx
    along = max(0.0, length - 2.0 * inset) / dx + 2.0 * max(0.0, height - inset) / dx
    return int(rows * along) + 2 * rows * rows
