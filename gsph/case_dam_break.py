"""The 3D dam breaks of the case API (:mod:`gsph.case_api`, which exports
them): a water column in an open box tank, around obstacles from triangle
meshes, and the dam breaks' defaults shared with 2D."""
from __future__ import annotations

import numpy as np

from . import fluid as fluid_mod
from . import geometry
from .case import CaseSetup, wall_gap
from .case_rules import DAM_BREAK_WALLS, G, refuse_oversize, sound_speed, spacing_dx


def _column_box(opts: dict, spacing: float, tank, column):
    """dx, the gap, the tank (L, W, H) and the box (lo, hi) of the column's
    lattice (:func:`gsph.walls3d.lattice3`): its first layers a gap off the
    tank's walls it touches."""
    dx = spacing_dx(opts, spacing)
    L, W, H = (float(v) for v in tank)
    (x0, y0, z0), (x1, y1, z1) = (tuple(float(v) for v in c) for c in column)
    if not (0.0 <= x0 < x1 <= L and 0.0 <= y0 < y1 <= W and 0.0 <= z0 < z1 <= H):
        raise geometry.GeometryError(
            f"column {column!r}: must be a box (lo, hi) inside the tank [0, {L:g}] x "
            f"[0, {W:g}] x [0, {H:g}] m")
    gap = wall_gap(opts, dx)
    lo = [max(a, gap - 0.5 * dx) for a in (x0, y0, z0)]
    hi = [min(b, e - gap + 0.5 * dx) for b, e in zip((x1, y1, z1), (L, W, H))]
    return dx, gap, (L, W, H), (lo, hi)


def dam_break_particle_count_3d(opts: dict, *, spacing, tank, column, obstacles=(),
                                **_ignored) -> int:
    """About the fluid and wall particles of :func:`dam_break_case_3d`."""
    from . import walls3d
    from .geometry3d import load
    dx, _, (L, W, H), (lo, hi) = _column_box(opts, spacing, tank, column)
    s = dx * opts["wall_spacing_ratio"]
    area = sum(load(m, "obstacle").area for m in obstacles)
    if walls3d.wall_model(opts, DAM_BREAK_WALLS) != "particles":
        return walls3d.lattice3_count(lo, hi, dx)
    return (walls3d.lattice3_count(lo, hi, dx) + walls3d.box_tank_count(L, W, H, s)
            + int(np.ceil(area / s ** 2)))


def dam_break_case_3d(opts: dict, *, name: str, spacing: float, tank, column,
                      obstacles=(), rho0: float = 1000.0, mu: float = 1e-3, g: float = G,
                      end_time: float = 1.0, output_every: float = 0.05,
                      **more) -> CaseSetup:
    """A water column released at t = 0 in an open box tank ``tank`` =
    (length, width, height) from the origin, z up: the column the box
    ``column`` = ((x0, y0, z0), (x1, y1, z1)) filled with the cubic lattice
    of ``spacing`` (m, at -gsph_resolution 1), around the closed triangle
    meshes ``obstacles`` (STL files' names or trimesh meshes) standing in
    the tank.  The tank's walls and the obstacles are Lennard-Jones facets
    (``-gsph_wall_model facets``, :data:`DAM_BREAK_WALLS`) or wall particles
    (no ghost nodes: an obstacle's edges are concave from the fluid), the tank's
    named by its planes in ``forces.csv`` (``xmin`` ... ``zmin``), the
    obstacles' together as ``other``.  c0 is ten times the speed of a fall
    from the column's top, sqrt(2 g z1)."""
    from . import walls3d
    from .geometry3d import facets, load, wall_particles, winding_number
    from scipy.spatial import cKDTree
    if opts["wall_model"] == "planes":
        raise geometry.GeometryError("-gsph_wall_model planes: the obstacles are not "
                                     "planes of the tank; take -gsph_wall_model facets "
                                     "or particles")
    model = opts["wall_model"] = walls3d.wall_model(opts, DAM_BREAK_WALLS)
    dam_break_defaults_3d(opts)
    dx, gap, (L, W, H), (lo, hi) = _column_box(opts, spacing, tank, column)
    refuse_oversize(f"the column at dx = {dx:.4g} m holds",
                     walls3d.lattice3_count(lo, hi, dx), opts, 3)
    meshes = [load(m, "obstacle") for m in obstacles]
    x = walls3d.lattice3(lo, hi, dx)
    s = dx * opts["wall_spacing_ratio"]
    wx, wn = walls3d.box_tank(L, W, H, s)
    ft, fn = walls3d.box_tank_facets(L, W, H)
    for mesh in meshes:
        if np.any(mesh.bounds[0] < -1e-9) or np.any(mesh.bounds[1] > np.array([L, W, H]) + 1e-9):
            raise geometry.GeometryError(f"obstacle spanning {mesh.bounds.tolist()}: must "
                                         f"stand inside the tank")
        ox, on = wall_particles(mesh, s)
        x = x[winding_number(mesh, x) < 0.5]
        # the normals into the fluid, out of the obstacle
        wx, wn = np.concatenate([wx, ox]), np.concatenate([wn, -on])
        ot, onr = facets(mesh, inward=False)
        ft, fn = np.concatenate([ft, ot]), np.concatenate([fn, onr])
    if meshes:
        d, _ = cKDTree(wx).query(x)
        x = x[d >= gap * (1.0 - 1e-9)]
    if not len(x):
        raise geometry.GeometryError(f"the column holds no particle at dx = {dx:.4g} m")
    top = float(x[:, 2].max()) + 0.5 * dx
    c0 = sound_speed(opts, float(np.sqrt(2.0 * g * top)), top, g)
    kappa = fluid_mod.tait_kappa(rho0, c0, opts["gamma"])
    rho = fluid_mod.hydrostatic_density(x[:, 2], top, rho0, kappa, opts["gamma"], g)
    if model != "particles":        # the particles kept the fill off the walls only
        wx, wn = np.zeros((0, 3)), np.zeros((0, 3))
    fields = dict(name=name, dx=dx, rho0=rho0, c0=c0, mu=mu, gravity=(0.0, 0.0, -g),
                  end_time=end_time, output_every=output_every, fluid_position=x,
                  fluid_velocity=np.zeros_like(x), fluid_density=rho,
                  fluid_mass=rho * dx ** 3, wall_position=wx, wall_normal=wn,
                  wall_planes=walls3d.box_tank_planes(L, W, H), wall_facets=(ft, fn),
                  height_scale=top,
                  dimension=3, wall_nodes="none")
    fields.update(more)
    return CaseSetup(**fields)


def dam_break_defaults(opts: dict) -> None:
    """The dam breaks' defaults (given options win): the leapfrog at CFL
    0.5, with linear MLS falling back to Shepard functions where the moment
    matrix's condition number passes 8 (20 in general), since at larger
    steps the layer draining down the left wall stops the run on the wider
    switch (docs/benchmarks.md, "Larger steps for linear MLS")."""
    from . import options
    options.case_default(opts, "scheme", "leapfrog")
    if opts["scheme"] == "leapfrog":
        options.case_default(opts, "cfl", 0.5)
        options.case_default(opts, "mls_cond_max", 8.0)


def dam_break_defaults_3d(opts: dict) -> None:
    """:func:`dam_break_defaults`, and the row-sum masses (56) bounded below
    at 0.3 of the physical masses, since linear-MLS row sums fall near zero
    where the 3D flow thins and ``a = f / M_L`` then blows up
    (docs/three-dimensions.md, "The row-sum masses in 3D")."""
    from . import options
    dam_break_defaults(opts)
    options.case_default(opts, "lumped_min", 0.3)
