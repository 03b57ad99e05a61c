"""The public API of a case file: a case of water in a tank from its
geometry (:mod:`gsph.geometry`), with everything that follows from it
derived, so that the file states the geometry and the physics only:

- the particle spacing ``dx`` from the file's spacing and ``-gsph_resolution``;
- the wall gap (:func:`gsph.case.wall_gap`), the fluid's lattice and its
  free surface (the top row plus half a spacing: the water level rounded
  to whole rows);
- c0 from the expected speed (:func:`sound_speed`), kappa (64), the
  hydrostatic densities (65) and the masses;
- the Lennard-Jones wall particles on every wall and obstacle, and the
  boundary nodes (ghosts) mirrored across the nearest wall facet
  (:mod:`gsph.facets`);
- the particle count for the memory check before the set-up
  (:func:`particle_count`), and the at-rest figures of ``summary.json``.

    from gsph import case_api

    SPEC = dict(name="my_tank", spacing=0.02, fluid=[...], walls=[[...]],
                obstacles=[[...]], end_time=1.0, output_every=0.1)

    def setup(opts):
        return case_api.tank_case(opts, **SPEC)

    def particle_count(opts):
        return case_api.particle_count(opts, **SPEC)
"""
from __future__ import annotations

import sys

import numpy as np

from . import facets as facets_mod
from . import fluid as fluid_mod
from . import geometry, mirror
from .case import CaseSetup, wall_gap
from .kernels import SUPPORT

from .case_rules import (DAM_BREAK_WALLS, G, TANK_WALLS,  # noqa: F401 (the API's names)
                         refuse_oversize, sound_speed, spacing_dx)


def _wall_mode(opts: dict, wall_nodes: str) -> str:
    return wall_nodes if opts["wall_nodes"] == "case" else opts["wall_nodes"]


def particle_count(opts: dict, *, spacing, fluid, walls=(), obstacles=(),
                   **_ignored) -> int:
    """About the fluid and wall particles and boundary nodes of
    :func:`tank_case` (from areas and lengths: nothing allocated)."""
    geo = geometry.build(fluid, walls, obstacles)
    dx = spacing_dx(opts, spacing)
    reach = 2.0 * SUPPORT * opts["hdx"] * dx
    length = sum(w.length for w in geo.walls) + sum(o.length for o in geo.obstacles)
    walls = geometry.wall_count(geo, dx * opts["wall_spacing_ratio"])
    return geometry.fill_count(geo, dx) + walls + int(length * reach / (dx * dx))


def _check_memory(opts: dict, geo, dx: float) -> None:
    """Refuse fluid regions whose particles would not fit in memory, before
    any is made (the likely cause: coordinates or spacing in another unit)."""
    n = geometry.fill_count(geo, dx)
    refuse_oversize(f"the fluid regions ({geo.region.area:.4g} m^2) at dx = {dx:.4g} m "
                     f"give", n, opts, 2)


def _warn(text: str | None) -> None:
    if text is None:
        return
    from petsc4py import PETSc
    if PETSc.COMM_WORLD.getRank() == 0:
        print(f"gsph: warning: {text}", file=sys.stderr)


def ghost_nodes(geo, x, dx: float, gap: float, opts: dict, mode: str) -> tuple:
    """The boundary nodes of ``-gsph_wall_nodes`` for the fluid ``x``: the
    mirror facets and corners (:class:`gsph.facets.Facets`), the owner rule
    that keeps each point behind the walls mirrored once, and the first
    ghosts (the particles' reflections, their mirror points the particles;
    the fixed rows of ``-gsph_wall_nodes_layout rows``).  Refused in one
    line where a corner is one the ghosts cannot fill.  Returns the
    particles (those within a quarter spacing of a facet moved out to it:
    :meth:`gsph.facets.Facets.pushed_out`) and the
    :class:`gsph.case.CaseSetup` fields."""
    for k, wall in enumerate(geo.walls):
        if len(wall.coords) < 3:
            raise geometry.GeometryError(
                f"-gsph_wall_nodes {mode}: wall {k} is one segment, which closes no "
                f"polygon round the fluid, and ghost nodes mirror across the walls "
                f"that do only: use -gsph_wall_nodes none (the Lennard-Jones walls "
                f"serve any wall)")
    return mirror_fields(facets_mod.Facets(geo, x, dx, gap), x, dx, opts, mode)


def mirror_fields(fc, x, dx: float, opts: dict, mode: str) -> tuple:
    """:func:`ghost_nodes` of the mirror facets ``fc`` (2D
    :class:`gsph.facets.Facets`, 3D :class:`gsph.facets3d.MeshFacets`):
    refused where they meet at an angle the ghosts cannot fill."""
    if fc.unsupported:
        where, angle = fc.unsupported[0]
        at = ", ".join(f"{c:.4g}" for c in where)
        raise geometry.GeometryError(
            f"-gsph_wall_nodes {mode}: the walls meet at {angle:.4g} degrees in the fluid at "
            f"({at}) m, and ghost nodes mirror across walls meeting {fc.served} "
            f"only: use -gsph_wall_nodes none there (the Lennard-Jones walls serve any angle)")
    behind = getattr(fc, "behind", None)
    if behind is not None:
        at = ", ".join(f"{c:.4g}" for c in behind)
        raise geometry.GeometryError(
            f"-gsph_wall_nodes {mode}: the fluid at ({at}) m lies behind the plane of a wall "
            f"facet, and ghost nodes mirror across walls convex where the water touches "
            f"them only: use -gsph_wall_nodes none (the Lennard-Jones walls serve any mesh)")
    x = fc.pushed_out(x, 0.25 * dx)
    planes = fc.planes
    reach = 2.0 * SUPPORT * opts["hdx"] * dx
    w = []
    groups = mirror.groups(planes, fc.corners, x, reach, fc, w)
    nodes = mirror.reflect_points(planes, groups, x)
    normals = np.zeros((len(nodes),) + 2 * x.shape[1:])
    at = 0
    for idx, chain in groups:
        for c, k in enumerate(chain):
            normals[at:at + len(idx), c] = fc.n[k]
        at += len(idx)
    src = np.concatenate([idx for idx, _ in groups])
    # the ghosts that bound the particles' cells (of a blend's two, the nearer facet's)
    bounding = nodes[np.concatenate(w) >= 0.5]
    return x, {"fixed_position": nodes, "bounding": bounding, "fixed_mirror": x[src],
               "fixed_normals": normals, "mirror_planes": planes,
               "mirror_corners": list(fc.corners), "mirror_keep": fc, "wall_nodes": mode}


def _at_rest_summary(rho0: float, g: float, surface: float, depth: float):
    """The figures of water at rest: the particle pressures' RMS deviation
    from rho0 g (H - y) (z in 3D) over rho0 g H, and the largest speed over
    sqrt(g H)."""
    def summary(sim):
        gat = sim.gather_fluid()
        p = fluid_mod.tait_pressure(gat["rho"], rho0, sim.cfg.kappa, sim.cfg.gamma)
        exact = rho0 * g * (surface - gat["x"][:, -1])
        rms = float(np.sqrt(np.mean((p - exact) ** 2)))
        vel = sim.fields["velocity"][sim.fields["kind"] == 0]
        vmax = float(sim.allreduce(float(np.sqrt((vel ** 2).sum(1)).max(initial=0.0)), "max"))
        scale = rho0 * g * depth
        return {"pressure_rms_deviation": rms, "pressure_scale": scale,
                "error": rms / scale,
                "error_measure": "RMS of the particle pressures off rho0 g (H - y), "
                                 "over rho0 g H",
                "max_speed": vmax, "max_speed_over_sqrt_gH": vmax / np.sqrt(g * depth),
                "surface": surface, "depth": depth}
    return summary


def tank_case(opts: dict, *, name: str, spacing: float, fluid, walls=(), obstacles=(),
              rho0: float = 1000.0, mu: float = 1e-3, g: float = G, speed: float = 0.0,
              end_time: float = 1.0, output_every: float = 0.1,
              wall_nodes: str = "freeslip", **more) -> CaseSetup:
    """A case of water at rest (hydrostatic) in the fluid regions ``fluid``
    (polygons), held by ``walls`` (polylines) around ``obstacles``
    (polygons), at the spacing ``spacing`` (m, at -gsph_resolution 1),
    under gravity ``g`` downwards; ``speed`` the flow speed expected (for
    c0); ``more``: further :class:`gsph.case.CaseSetup` fields."""
    geo = geometry.build(fluid, walls, obstacles)
    dx = spacing_dx(opts, spacing)
    _check_memory(opts, geo, dx)
    _warn(geometry.large_domain_warning(geo))
    gap = wall_gap(opts, dx)
    x = geometry.fill(geo, dx, gap)
    surface = float(x[:, 1].max()) + 0.5 * dx
    depth = surface - geo.region.bounds[1]
    c0 = sound_speed(opts, speed, depth, g)
    kappa = fluid_mod.tait_kappa(rho0, c0, opts["gamma"])
    mode = _wall_mode(opts, wall_nodes)
    x, nodes = (ghost_nodes(geo, x, dx, gap, opts, mode) if mode != "none" and geo.walls
                else (x, {"wall_nodes": wall_nodes}))
    rho = fluid_mod.hydrostatic_density(x[:, 1], surface, rho0, kappa, opts["gamma"], g)
    wx, wn = geometry.wall_particles(geo, dx * opts["wall_spacing_ratio"])
    facets = geometry.wall_facets(geo, dx * opts["wall_spacing_ratio"])
    vol = (geometry.cell_areas(x, nodes.pop("bounding"), surface, dx)
           if "bounding" in nodes else np.full(len(x), dx * dx))
    fields = dict(name=name, dx=dx, rho0=rho0, c0=c0, mu=mu, gravity=(0.0, -g),
                  end_time=end_time, output_every=output_every, fluid_position=x,
                  fluid_velocity=np.zeros_like(x), fluid_density=rho,
                  fluid_mass=rho * vol, wall_position=wx, wall_normal=wn,
                  wall_facets=facets, height_scale=depth,
                  summary=_at_rest_summary(rho0, g, surface, depth))
    fields.update(nodes)
    fields.update(more)
    return CaseSetup(**fields)


def _mesh_count(opts: dict, mesh, spacing: float, level: float) -> tuple:
    """dx, the particles below ``level``, and the share of the height below it."""
    dx = spacing_dx(opts, spacing)
    lo, hi = mesh.bounds
    share = min(1.0, max(0.0, (level - lo[2]) / (hi[2] - lo[2])))
    return dx, int(np.ceil(mesh.volume * share / dx ** 3)), share


def tank_particle_count_3d(opts: dict, *, spacing, tank, level, wall_nodes="freeslip",
                           **_ignored) -> int:
    """About the fluid and wall particles and ghost nodes of
    :func:`tank_case_3d` (nothing allocated; the ghosts from the area below
    the level, twice a support deep)."""
    from . import geometry3d
    from .walls3d import wall_model
    mesh = geometry3d.load(tank, "tank")
    dx, n, share = _mesh_count(opts, mesh, spacing, level)
    if _wall_mode(opts, wall_nodes) != "none":
        n += int(np.ceil(mesh.area * share * 2.0 * SUPPORT * opts["hdx"] / dx ** 2))
    if wall_model(opts, TANK_WALLS) != "particles":
        return n
    return n + int(np.ceil(mesh.area / (dx * opts["wall_spacing_ratio"]) ** 2))


def tank_case_3d(opts: dict, *, name: str, spacing: float, tank, level: float,
                 rho0: float = 1000.0, mu: float = 1e-3, g: float = G, speed: float = 0.0,
                 end_time: float = 1.0, output_every: float = 0.1,
                 wall_nodes: str = "freeslip", **more) -> CaseSetup:
    """A 3D case of water at rest in the closed triangle mesh ``tank`` (an
    STL file's name or a trimesh mesh: :mod:`gsph.geometry3d`) up to the
    height ``level`` (z, m), its walls the mesh's Lennard-Jones facets
    (``-gsph_wall_model facets``, :data:`TANK_WALLS`) or particles; the rest
    as :func:`tank_case`.  With ``-gsph_wall_nodes`` other than none the
    ghost nodes mirror across the mesh's facets
    (:class:`gsph.facets3d.MeshFacets`)."""
    from . import geometry3d
    from .walls3d import wall_model
    mesh = geometry3d.load(tank, "tank")
    dx, n, _ = _mesh_count(opts, mesh, spacing, level)
    refuse_oversize(f"the tank below z = {level:.4g} m at dx = {dx:.4g} m holds", n, opts, 3)
    _warn(geometry3d.large_domain_warning(mesh))
    mode = _wall_mode(opts, wall_nodes)
    gap = wall_gap(opts, dx)
    model = opts["wall_model"] = wall_model(opts, TANK_WALLS)
    wx, wn = geometry3d.wall_particles(mesh, dx * opts["wall_spacing_ratio"])
    x = geometry3d.fill(mesh, dx, gap, level, wx)
    facets = geometry3d.facets(mesh, inward=True)
    nodes = {"wall_nodes": "none"}
    if mode != "none":
        from .facets3d import MeshFacets
        x, nodes = mirror_fields(MeshFacets(mesh, x, dx, gap), x, dx, opts, mode)
        nodes.pop("bounding")         # the volumes stay dx^3
    if model != "particles":        # the particles kept the fill off the walls only
        wx, wn = np.zeros((0, 3)), np.zeros((0, 3))
    surface = float(x[:, 2].max()) + 0.5 * dx
    depth = surface - float(mesh.bounds[0][2])
    c0 = sound_speed(opts, speed, depth, g)
    kappa = fluid_mod.tait_kappa(rho0, c0, opts["gamma"])
    rho = fluid_mod.hydrostatic_density(x[:, 2], surface, rho0, kappa, opts["gamma"], g)
    fields = dict(name=name, dx=dx, rho0=rho0, c0=c0, mu=mu, gravity=(0.0, 0.0, -g),
                  end_time=end_time, output_every=output_every, fluid_position=x,
                  fluid_velocity=np.zeros_like(x), fluid_density=rho,
                  fluid_mass=rho * dx ** 3, wall_position=wx, wall_normal=wn,
                  wall_facets=facets,
                  height_scale=depth, summary=_at_rest_summary(rho0, g, surface, depth),
                  dimension=3, **nodes)
    fields.update(more)
    return CaseSetup(**fields)


# the 3D dam breaks (their own module, the public names here)
from .case_dam_break import (dam_break_case_3d, dam_break_defaults,  # noqa: E402,F401
                             dam_break_defaults_3d, dam_break_particle_count_3d)
