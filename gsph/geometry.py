"""Fluid regions, walls and obstacles from 2D polygons and polylines.

A case's geometry in the plane, built on shapely (GEOS): its validity
checks, point-in-polygon tests, distances and polygon overlays are robust
and vectorised over the particles, which is what filling a region with a
lattice and refusing bad geometry need.

- fluid regions: polygons, filled with the case's square lattice (less the
  obstacles);
- walls: polylines (a tank's sides and floor: the polygon that closes a
  polyline between its ends holds the fluid; a closed one is a closed
  vessel);
- obstacles: polygons of solid inside the fluid.

:func:`build` refuses geometry that cannot be a case (:class:`GeometryError`,
one line); :mod:`gsph.facets` gives the boundary nodes' mirror facets.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import shapely
from shapely.geometry import LinearRing, LineString, Polygon
from shapely.ops import unary_union
from shapely.validation import explain_validity

from .case import GeometryError
from .walls import polyline_facets, wall_polyline

__all__ = ["GeometryError", "Geometry2D", "build", "fill", "fill_count", "wall_particles",
           "wall_facets", "wall_count", "cell_areas", "large_domain_warning", "polygon",
           "polyline"]

#: a domain larger than this (m) is likely in the wrong unit (mm for m)
LARGE_DOMAIN = 100.0




@dataclass
class Geometry2D:
    fluid: list            # shapely Polygons
    walls: list            # shapely LineStrings
    obstacles: list        # shapely Polygons

    @property
    def containers(self) -> list:
        """The polygons the walls close between their ends (a wall of one
        segment, a baffle, closes none)."""
        return [Polygon(w.coords) for w in self.walls if len(w.coords) >= 3]

    @property
    def region(self):
        """The fluid: the union of the fluid regions less the obstacles."""
        return unary_union(self.fluid).difference(unary_union(self.obstacles))

    @property
    def solid_lines(self):
        """Every wall line the fluid meets: the walls and the obstacles' outlines."""
        return unary_union(list(self.walls) + [o.exterior for o in self.obstacles])

    def bounds(self) -> tuple:
        parts = list(self.fluid) + list(self.walls) + list(self.obstacles)
        return unary_union(parts).bounds


def _coords(points, what: str, least: int) -> np.ndarray:
    try:
        a = np.asarray(points, dtype=float)
    except (TypeError, ValueError):
        raise GeometryError(f"{what}: not a list of (x, y) points") from None
    if a.ndim != 2 or a.shape[1] != 2 or len(a) < least:
        raise GeometryError(f"{what}: needs at least {least} (x, y) points, got "
                            f"shape {a.shape}")
    if not np.all(np.isfinite(a)):
        raise GeometryError(f"{what}: has a non-finite coordinate")
    return a


def polygon(points, what: str) -> Polygon:
    """A valid polygon of positive area from ``points`` (or a shapely Polygon)."""
    poly = points if isinstance(points, Polygon) else Polygon(_coords(points, what, 3))
    if not poly.is_valid:
        raise GeometryError(f"{what}: not a simple polygon "
                            f"({explain_validity(poly)})")
    if poly.area <= 0.0:
        raise GeometryError(f"{what}: has no area")
    return poly


def polyline(points, what: str) -> LineString:
    """A polyline from ``points`` (or a shapely LineString) whose closing
    polygon is simple."""
    line = points if isinstance(points, LineString) else LineString(_coords(points, what, 2))
    if not line.is_simple:
        raise GeometryError(f"{what}: crosses itself")
    if len(line.coords) >= 3 and not Polygon(line.coords).is_valid:
        raise GeometryError(f"{what}: the polygon its ends close crosses itself")
    return line


def build(fluid, walls=(), obstacles=()) -> Geometry2D:
    """The geometry of fluid regions, walls and obstacles (lists of point
    lists), refused where it cannot be a case: a region that is no simple
    polygon, fluid regions that overlap, fluid outside every wall, a wall
    that crosses the fluid, an obstacle outside the fluid."""
    geo = Geometry2D([polygon(p, f"fluid region {k}") for k, p in enumerate(fluid)],
                     [polyline(p, f"wall {k}") for k, p in enumerate(walls)],
                     [polygon(p, f"obstacle {k}") for k, p in enumerate(obstacles)])
    if not geo.fluid:
        raise GeometryError("no fluid region given")
    scale = max(np.ptp(np.reshape(geo.bounds(), (2, 2)), axis=0))
    tol = 1e-9 * scale * scale
    for i, a in enumerate(geo.fluid):
        for j in range(i + 1, len(geo.fluid)):
            both = a.intersection(geo.fluid[j]).area
            if both > tol:
                raise GeometryError(f"fluid regions {i} and {j} overlap ({both:.3g} m^2 in "
                                    f"both): give each part of the fluid once")
    if geo.containers:
        inside = unary_union(geo.containers).buffer(1e-9 * scale)
        for k, region in enumerate(geo.fluid):
            out = region.difference(inside).area
            if out > tol:
                raise GeometryError(f"fluid region {k} lies outside every wall ({out:.3g} m^2 "
                                    f"of its {region.area:.3g} m^2): the walls must hold it")
    fluid_all = unary_union(geo.fluid)
    for k, wall in enumerate(geo.walls):
        through = wall.intersection(fluid_all.buffer(-1e-9 * scale)).length
        if through > 1e-9 * scale:
            raise GeometryError(f"wall {k} crosses the fluid ({through:.3g} m of it inside "
                                f"a fluid region): a wall may only bound the fluid")
    for k, obs in enumerate(geo.obstacles):
        if not obs.intersects(fluid_all.buffer(-1e-9 * scale)):
            raise GeometryError(f"obstacle {k} does not reach into any fluid region")
    if geo.region.area <= tol:
        raise GeometryError("the obstacles leave no fluid")
    return geo


def large_domain_warning(geo: Geometry2D) -> str | None:
    """A line warning of a domain larger than :data:`LARGE_DOMAIN` (a unit
    mix-up: coordinates in mm read as m), or None."""
    size = max(np.ptp(np.reshape(geo.bounds(), (2, 2)), axis=0))
    if size > LARGE_DOMAIN:
        return (f"the geometry spans {size:.4g} m (over {LARGE_DOMAIN:g} m): are its "
                f"coordinates in metres?")
    return None


def lattice_origin(geo: Geometry2D, dx: float, gap: float) -> np.ndarray:
    """The lattice's origin: ``gap`` inside the fluid's lowest and leftmost
    extent where walls bound it (the first rows and columns at the wall
    force's reach), half a spacing inside where none does."""
    minx, miny = geo.region.bounds[:2]
    off = gap if geo.walls or geo.obstacles else 0.5 * dx
    return np.array([minx + off, miny + off])


def fill_count(geo: Geometry2D, dx: float) -> int:
    """About the number of lattice points of :func:`fill` (from the area,
    nothing allocated)."""
    return int(np.ceil(geo.region.area / (dx * dx)))


def fill(geo: Geometry2D, dx: float, gap: float) -> np.ndarray:
    """The lattice points of spacing ``dx`` inside the fluid (the regions
    less the obstacles) at ``gap`` or more from every wall and obstacle."""
    region = geo.region
    minx, miny, maxx, maxy = region.bounds
    o = lattice_origin(geo, dx, gap)
    xs = o[0] + dx * np.arange(int(np.floor((maxx - o[0]) / dx)) + 1)
    ys = o[1] + dx * np.arange(int(np.floor((maxy - o[1]) / dx)) + 1)
    X, Y = np.meshgrid(xs, ys, indexing="ij")
    x = np.column_stack([X.ravel(), Y.ravel()])
    x = x[shapely.contains_xy(region, x[:, 0], x[:, 1])]
    if geo.walls or geo.obstacles:
        d = shapely.distance(geo.solid_lines, shapely.points(x))
        x = x[d >= gap * (1.0 - 1e-9)]
    if not len(x):
        raise GeometryError(f"the fluid regions hold no particle at dx = {dx:.4g} m "
                            f"{gap:.4g} m from the walls")
    return x


def _ring_particles(coords, spacing: float, side: float):
    """Wall particles around a closed ring (first point not repeated at
    the end), the first vertex's normal the mean of its two segments'."""
    pts = np.asarray(coords, dtype=float)
    wx, wn = wall_polyline(pts, spacing, side)
    wx, wn = wx[:-1], wn[:-1]
    d0, d1 = pts[1] - pts[0], pts[-1] - pts[-2]
    n0 = side * np.array([-d0[1], d0[0]]) / np.hypot(*d0)
    n1 = side * np.array([-d1[1], d1[0]]) / np.hypot(*d1)
    first = n0 + n1
    wn[0] = first / np.hypot(*first)
    return wx, wn


def wall_particles(geo: Geometry2D, spacing: float):
    """The Lennard-Jones wall particles (113) on every wall and obstacle
    outline, about ``spacing`` apart, with unit normals into the fluid:
    into the polygon a wall closes, out of an obstacle (but for the part of
    its outline on a wall).  Returns (positions, normals)."""
    xs, ns = [], []
    for wall in geo.walls:
        pts = np.asarray(wall.coords)
        closed = len(pts) > 3 and np.allclose(pts[0], pts[-1])
        # the fluid on the left of a wall walked counter-clockwise round its polygon
        side = 1.0 if len(pts) < 3 or LinearRing(pts).is_ccw else -1.0
        wx, wn = (_ring_particles(pts, spacing, side) if closed
                  else wall_polyline(pts, spacing, side))
        xs.append(wx)
        ns.append(wn)
    for obs in geo.obstacles:
        ring = np.asarray(shapely.geometry.polygon.orient(obs, 1.0).exterior.coords)
        wx, wn = _ring_particles(ring, spacing, -1.0)         # ccw: the solid on the left
        xs.append(wx)
        ns.append(wn)
    if not xs:
        return np.zeros((0, 2)), np.zeros((0, 2))
    wx, wn = np.concatenate(xs), np.concatenate(ns)
    # none where a wall and an obstacle meet (a block's foot, the floor under
    # it): the outline there faces solid, not fluid
    free = (unary_union(geo.containers) if geo.containers
            else unary_union(geo.fluid).buffer(spacing))
    free = free.difference(unary_union(geo.obstacles)).buffer(1e-6 * spacing)
    probe = wx + 0.5 * spacing * wn
    faces = shapely.contains_xy(free, probe[:, 0], probe[:, 1])
    return wx[faces], wn[faces]


def wall_facets(geo: Geometry2D, spacing: float):
    """The walls and the obstacles' outlines as segments (gsph.wall_facets),
    normals into the fluid as :func:`wall_particles`' (the walls split where
    an obstacle stands on them, the parts facing solid left out): (vertices
    (m, 2, 2), normals (m, 2))."""
    solid = unary_union(geo.obstacles)
    segs, nrms = [], []

    def add(coords, side):
        pts = np.asarray(coords, dtype=float)
        if len(pts) >= 2:
            v, n = polyline_facets(pts, side)
            segs.append(v)
            nrms.append(n)

    for wall in geo.walls:
        pts = np.asarray(wall.coords)
        side = 1.0 if len(pts) < 3 or LinearRing(pts).is_ccw else -1.0
        free_part = wall.difference(solid) if geo.obstacles else wall
        for piece in getattr(free_part, "geoms", [free_part]):
            if not piece.is_empty:
                add(piece.coords, side)
    for obs in geo.obstacles:
        add(shapely.geometry.polygon.orient(obs, 1.0).exterior.coords, -1.0)
    if not segs:
        return np.zeros((0, 2, 2)), np.zeros((0, 2))
    v, n = np.concatenate(segs), np.concatenate(nrms)
    free = (unary_union(geo.containers) if geo.containers
            else unary_union(geo.fluid).buffer(spacing))
    free = free.difference(solid).buffer(1e-6 * spacing)
    probe = v.mean(axis=1) + 0.5 * spacing * n
    faces = shapely.contains_xy(free, probe[:, 0], probe[:, 1])
    return v[faces], n[faces]


def wall_count(geo: Geometry2D, spacing: float) -> int:
    """About the number of wall particles of :func:`wall_particles`."""
    length = sum(w.length for w in geo.walls) + sum(o.length for o in geo.obstacles)
    return int(np.ceil(length / spacing)) + len(geo.walls)


def cell_areas(x, ghosts, surface: float, dx: float) -> np.ndarray:
    """Each particle's volume: the area of its Voronoi cell among the
    particles ``x`` and their reflections ``ghosts`` behind the walls, below
    the free surface ``surface``.  The reflections bound the cells at the
    walls' facets, so the volumes fill the fluid exactly; on the lattice
    away from walls that cross it aslant each is dx^2."""
    pts = np.concatenate([x, ghosts])
    lo, hi = pts.min(0) - 4.0 * dx, pts.max(0) + 4.0 * dx
    frame = shapely.box(lo[0], lo[1], hi[0], hi[1])
    cells = shapely.voronoi_polygons(shapely.multipoints(pts), extend_to=frame, ordered=True)
    below = shapely.box(lo[0], lo[1], hi[0], surface)
    return shapely.area(shapely.intersection(np.asarray(cells.geoms)[:len(x)], below))
