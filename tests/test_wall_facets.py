"""Lennard-Jones walls from mesh facets (gsph/wall_facets.py,
gsph/facet_integrals.py): a facet's force is the integral of (113) over
its wall particles' continuum, facets sharing edges add up to their union
to round-off, the cell list finds every facet in reach, the loads are the
forces' reactions, and the mesh cases run on them without wall particles
(the 3D box tank on facets: tests/test_wall_planes.py)."""
import json
import math
import os

import numpy as np
import pytest
import trimesh

from conftest import ROOT, run_gsph
from gsph.facet_integrals import segment_integral, triangle_integral
from gsph.lennard_jones import wall_forces
from gsph.wall_facets import (cell_list, closest_points, facet_forces, frames,
                              nearest_facets)

R0, A = 1.0, 1.0


def g(r):
    """(113) per unit A, zero beyond r0."""
    return np.where(r < R0, (R0 / r) ** 4 / r - (R0 / r) ** 2 / r, 0.0)


def grid_integral(p, tri, z, n=2000):
    """The integral of (113) over the triangle ``tri`` (3, 2) by the
    midpoint rule on an n x n grid over the disc around the foot ``p``."""
    R = math.sqrt(R0 ** 2 - z ** 2)
    c = (np.arange(n) + 0.5) / n * 2.0 * R - R
    X, Y = np.meshgrid(c + p[0], c + p[1])
    inside = np.ones_like(X, dtype=bool)
    for a, b in zip(tri, np.roll(tri, -1, axis=0)):
        inside &= (b[0] - a[0]) * (Y - a[1]) - (b[1] - a[1]) * (X - a[0]) >= 0.0
    r = np.sqrt(z ** 2 + (X - p[0]) ** 2 + (Y - p[1]) ** 2)
    return float((g(r) * inside).sum()) * (2.0 * R / n) ** 2


TRI = np.array([[0.0, 0.0], [1.3, 0.2], [0.4, 0.9]])


@pytest.mark.parametrize("p, z", [((0.5, 0.3), 0.4), ((0.1, -0.2), 0.3),
                                  ((0.6, 0.6), 0.8), ((1.3, 0.2), 0.2), ((-0.5, 0.5), 0.3)])
def test_the_triangle_integral_against_a_fine_grid(p, z):
    """Feet inside, outside, next to an edge and on a vertex of a triangle
    smaller than the disc: the closed form against the midpoint rule."""
    exact = triangle_integral(p[0], p[1], TRI, z, R0)
    assert exact == pytest.approx(grid_integral(p, TRI, z), rel=5e-4, abs=1e-4)


def test_far_from_its_edges_a_triangle_is_the_plane():
    """The plane's closed form of gsph.wall_planes, 2 pi r0 (u - 1)^2 (u +
    2)/3, to round-off."""
    big = np.array([[-50.0, -50.0], [50.0, -50.0], [0.0, 60.0]])
    for z in (0.2, 0.5, 0.9):
        u = R0 / z
        plane = 2.0 * math.pi * R0 * (u - 1) ** 2 * (u + 2) / 3.0
        assert triangle_integral(0.1, 0.3, big, z, R0) == pytest.approx(plane, rel=1e-13)


def test_facets_sum_to_their_union():
    """A square as two triangles either way and as a fan of eight about an
    inner point: the same force at feet over the shared edges, the
    vertices, the square's edges and beyond, to round-off."""
    s = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])
    one = [s[[0, 1, 2]], s[[0, 2, 3]]]
    other = [s[[0, 1, 3]], s[[1, 2, 3]]]
    ring = np.array([[0, 0], [.5, 0], [1, 0], [1, .5], [1, 1], [.5, 1], [0, 1], [0, .5]])
    c = np.array([0.3, 0.6])
    fan = [np.array([c, ring[k], ring[(k + 1) % 8]]) for k in range(8)]
    for p in [(0.5, 0.5), (0.0, 0.0), (1.0, 0.5), (0.3, 0.6), (-0.2, 0.4), (1.4, 1.3)]:
        for z in (0.3, 0.7):
            sums = [sum(triangle_integral(p[0], p[1], t, z, R0) for t in tris)
                    for tris in (one, other, fan)]
            assert sums[1] == pytest.approx(sums[0], rel=1e-12, abs=1e-14)
            assert sums[2] == pytest.approx(sums[0], rel=1e-12, abs=1e-14)


def test_the_segment_integral():
    """2D: the closed form against the trapezoidal rule, the line's far
    from its ends, and two segments summing to their union."""
    z = 0.4
    s = np.linspace(-0.3, 0.7, 400001)
    # the foot at 0.3 along the segment [0, 1]: s from -0.3 to 0.7 about it
    trap = np.trapz(g(np.sqrt(z ** 2 + s ** 2)), s)
    assert segment_integral(0.3, 1.0, z, R0) == pytest.approx(trap, rel=1e-8)
    s = np.linspace(-R0, R0, 400001)
    line = np.trapz(g(np.sqrt(z ** 2 + s ** 2)), s)
    assert segment_integral(50.0, 100.0, z, R0) == pytest.approx(line, rel=1e-8)
    for foot in (-0.3, 0.0, 0.35, 0.8, 1.2):
        parts = segment_integral(foot, 0.35, z, R0) + segment_integral(foot - 0.35, 0.65, z, R0)
        assert parts == pytest.approx(segment_integral(foot, 1.0, z, R0), rel=1e-13, abs=1e-15)


def _mesh_cylinder(sides=12, radius=1.0, height=1.5):
    """The side and floor triangles of a cylinder tank, normals inwards."""
    th = 2.0 * np.pi * np.arange(sides) / sides
    ring = np.column_stack([radius * np.cos(th), radius * np.sin(th)])
    tris, nrm = [], []
    for k in range(sides):
        a, b = ring[k], ring[(k + 1) % sides]
        lo_a, lo_b = np.append(a, 0.0), np.append(b, 0.0)
        hi_a, hi_b = np.append(a, height), np.append(b, height)
        n_in = -np.append((a + b) / np.linalg.norm(a + b), 0.0)
        tris += [[lo_a, lo_b, hi_b], [lo_a, hi_b, hi_a]]
        nrm += [n_in, n_in]
        tris.append([[0.0, 0.0, 0.0], lo_a, lo_b])
        nrm.append([0.0, 0.0, 1.0])
    return np.array(tris), np.array(nrm)


def _brute_forces(x, v, tris, nrm, r0, switch=True):
    """The facets' force on each point, every facet tried."""
    o, n, e, q = frames(tris, nrm)
    F = np.zeros_like(x)
    for j, xj in enumerate(x):
        for k in range(len(tris)):
            z = (xj - o[k]) @ n[k]
            if not 0.0 < z < r0 or (switch and v[j] @ n[k] >= 0.0):
                continue
            u, w = (xj - o[k]) @ e[k, 0], (xj - o[k]) @ e[k, 1]
            F[j] += triangle_integral(u, w, q[k], z, r0) * n[k]
    return F


def test_the_cell_list_finds_every_facet_in_reach():
    """Random points in and near a cylinder tank of 36 triangles: the
    forces through the cell list are the forces over every facet, and the
    nearest facet is the brute-force one."""
    rng = np.random.default_rng(3)
    tris, nrm = _mesh_cylinder()
    r0 = 0.15
    x = np.column_stack([rng.uniform(-1.1, 1.1, 3000), rng.uniform(-1.1, 1.1, 3000),
                         rng.uniform(-0.1, 0.6, 3000)])
    v = rng.normal(size=x.shape)
    o, n, e, q = (np.ascontiguousarray(a) for a in frames(tris, nrm))
    grid = cell_list(tris, n, 2.0 * r0)
    F, count, j, k, mag = facet_forces(x, v, np.ones(len(x)), *grid, o, n, e, q, r0, 1.0,
                                       1.0, True, True)
    ref = _brute_forces(x, v, tris, nrm, r0)
    assert count > 200 and len(j) == count
    # round-off of the edges' sums, against the largest force (a point 1e-3 r0 off a wall)
    np.testing.assert_allclose(F, ref, rtol=1e-12, atol=1e-14 * np.abs(ref).max())
    # the contacts are the forces (the loads' reactions sum to them)
    back = np.zeros_like(F)
    np.add.at(back, j, mag[:, None] * n[k])
    np.testing.assert_allclose(back, F, rtol=1e-13, atol=1e-13)
    near = nearest_facets(x, *grid, o, n, e, q, 2.0 * r0, 1e-12)
    for jj in rng.choice(len(x), 300, replace=False):
        z = np.einsum("kc,kc->k", x[jj] - o, n)
        foot = np.einsum("kac,kc->ka", e, x[jj] - o)
        inside = np.array([all((qk[(a + 1) % 3, 0] - qk[a, 0]) * (fw - qk[a, 1])
                               - (qk[(a + 1) % 3, 1] - qk[a, 1]) * (fu - qk[a, 0]) >= -1e-12
                               for a in range(3)) for qk, (fu, fw) in zip(q, foot)])
        ok = (z > 0) & (z < 2.0 * r0) & inside
        want = int(np.argmin(np.where(ok, z, np.inf))) if ok.any() else -1
        assert near[jj] == want or (want >= 0 and z[near[jj]] == z[want])
    # the contact points lie on their facets
    foot = closest_points(x[j], tris[k])
    assert np.abs(np.einsum("mc,mc->m", foot - o[k], n[k])).max() < 1e-12


def test_a_facet_is_the_continuum_of_its_wall_particles():
    """(113) summed over wall particles at spacing r0/40 on a triangle
    under a fluid particle near its corner tends to the facet's force."""
    ds = R0 / 40.0
    tri = np.array([[0.0, 0.0, 0.0], [2.0, 0.0, 0.0], [0.0, 2.0, 0.0]])
    k = np.arange(0, 81)
    X, Y = np.meshgrid(k * ds, k * ds, indexing="ij")
    keep = X + Y <= 2.0
    xw = np.column_stack([X[keep], Y[keep], np.zeros(keep.sum())])
    nw = np.tile([0.0, 0.0, 1.0], (len(xw), 1))
    x = np.array([[0.21, 0.33, 0.45]])
    v = np.array([[0.0, 0.0, -1.0]])
    ip = np.array([0, len(xw)], dtype=np.int64)
    ind = np.arange(len(xw), dtype=np.int32)
    F, _, _ = wall_forces(ip, ind, x, v, np.ones(1), xw, nw, np.zeros_like(xw), R0, A,
                          True, 0.0, False)
    o, n, e, q = (np.ascontiguousarray(a) for a in frames(tri[None], np.array([[0, 0, 1.0]])))
    Ff = facet_forces(x, v, np.ones(1), *cell_list(tri[None], n, R0), o, n, e, q, R0, A,
                      1.0 / ds ** 2, True, False)[0]
    # the lattice's rows on the triangle's two legs carry half a row's weight each
    assert Ff[0, 2] == pytest.approx(F[0, 2], rel=3e-2)
    assert Ff[0, 0] == Ff[0, 1] == 0.0


def test_the_mesh_cases_run_on_their_facets(tmp_path):
    """The STL cylinder tank and the SPHERIC box obstacle with -gsph_wall_model
    facets: no wall particles, the meshes' triangles in walls.vtk, and the
    box's load in forces.csv."""
    for name, steps in (("cylinder_tank", 5), ("obstacle_3d", 3)):
        out = tmp_path / name
        run_gsph("-gsph_case", os.path.join(ROOT, "examples", f"{name}.py"), "-gsph_wall_model", "facets",
                 "-ts_max_steps", steps, "-gsph_png", "0", "-gsph_output_dir", out)
        s = json.loads((out / "summary.json").read_text())
        assert s["n_wall"] == 0 and s["wall_model"] == "facets"
        stl = "cylinder_tank.stl" if name == "cylinder_tank" else "obstacle_box.stl"
        faces = len(trimesh.load_mesh(os.path.join(ROOT, "examples", stl)).faces)
        # the obstacle's triangles beside the tank's ten
        m = faces + (10 if name == "obstacle_3d" else 0)
        assert f"\nPOLYGONS {m} {4 * m}\n" in (out / "walls.vtk").read_text()
    assert "Fx_other" in (tmp_path / "obstacle_3d" / "forces.csv").read_text().splitlines()[0]


def test_facets_are_refused_where_the_case_has_none(tmp_path):
    p = run_gsph("-gsph_case", "gate", "-gsph_wall_model", "facets",
                 "-gsph_output_dir", tmp_path / "o", check=False)
    assert p.returncode == 2
    lines = [ln for ln in p.stderr.splitlines() if "error" in ln]
    assert len(lines) == 1 and "-gsph_wall_model facets" in lines[0], p.stderr
    assert "valid: particles" in lines[0]
    assert not (tmp_path / "o").exists()


def test_the_picture_cuts_the_facets_at_its_slice():
    """The open box's triangles cut at mid-width: the outline of the tank
    in the slice, its walls' height twice and its length once."""
    from gsph.output import slice_segments
    from gsph.walls3d import box_tank_facets
    L, W, H = 1.5, 0.4, 0.7
    seg = slice_segments(box_tank_facets(L, W, H)[0], 0.5 * W)
    assert np.linalg.norm(seg[:, 1] - seg[:, 0], axis=1).sum() == pytest.approx(2 * H + L)
    assert np.abs(seg[:, :, 0]).max() == pytest.approx(L) and seg[:, :, 1].min() == 0.0


def test_a_2d_geometry_gives_its_facets():
    """The sloped tank with a block on its floor: the floor split where the
    block stands, the block's foot left out, every normal into the fluid
    (a point a little along it lies in the water), the facets' length the
    walls' and the block's sides', and walls.vtk written beside the frames
    of a run on the wall particles."""
    from gsph import geometry
    water = [(0.0, 0.0), (1.0, 0.0), (1.0 + 0.5 * np.tan(np.pi / 6), 0.5), (0.0, 0.5)]
    slope = [(0.0, 0.6), (0.0, 0.0), (1.0, 0.0), (1.0 + 0.6 * np.tan(np.pi / 6), 0.6)]
    block = [(0.3, 0.0), (0.5, 0.0), (0.5, 0.15), (0.3, 0.15)]
    geo = geometry.build([water], [slope], [block])
    v, n = geometry.wall_facets(geo, 0.01)
    assert len(v) == 7
    length = np.linalg.norm(v[:, 1] - v[:, 0], axis=1).sum()
    assert length == pytest.approx(0.6 + 0.8 + 0.6 / np.cos(np.pi / 6) + 0.15 * 2 + 0.2)
    probe = v.mean(axis=1) + 0.01 * n
    import shapely
    assert shapely.contains_xy(geo.region.buffer(1e-9), probe[:, 0], probe[:, 1])[
        probe[:, 1] < 0.5].all()
    assert np.allclose(np.linalg.norm(n, axis=1), 1.0)


def test_walls_vtk_beside_particle_walls(tmp_path):
    out = tmp_path / "o"
    run_gsph("-gsph_case", os.path.join(ROOT, "examples", "sloped_tank.py"), "-ts_max_steps", 2,
             "-gsph_png", "0", "-gsph_output_dir", out)
    assert json.loads((out / "summary.json").read_text())["wall_model"] == "particles"
    assert "\nLINES 7 21\n" in (out / "walls.vtk").read_text()


def _polar_reference(p, tri, z):
    """The triangle integral by adaptive quadrature in polar coordinates
    about the foot (scipy), for feet outside the triangle."""
    from scipy import integrate
    R = math.sqrt(R0 ** 2 - z ** 2)

    def radial(th):
        d = np.array([math.cos(th), math.sin(th)])
        hits = []
        for a, b in zip(tri, np.roll(tri, -1, axis=0)):
            M = np.column_stack([d, a - b])
            if abs(np.linalg.det(M)) > 1e-15:
                t, u = np.linalg.solve(M, a - np.asarray(p))
                if 0.0 <= u <= 1.0 and t > 0.0:
                    hits.append(t)
        if len(hits) < 2:
            return 0.0
        lo, hi = min(min(hits), R), min(max(hits), R)
        f = lambda rho: float(g(math.sqrt(z * z + rho * rho))) * rho     # noqa: E731
        return integrate.quad(f, lo, hi, epsabs=1e-14, epsrel=1e-12)[0] if hi > lo else 0.0

    return integrate.quad(radial, 0.0, 2.0 * math.pi, limit=400, epsabs=1e-12,
                          epsrel=1e-10)[0]


@pytest.mark.parametrize("p, z", [((0.5, -0.3), 1e-6), ((-0.5, -0.5), 1e-5),
                                  ((0.5, -0.3), 1e-3)])
def test_a_foot_beside_a_facet_near_its_plane(p, z):
    """A particle just above the plane of a triangle it is beside (an
    obstacle's top seen from its side): the force is the far part of the
    disc's, O(1), not the round-off of terms of size r0^4/z^3."""
    assert triangle_integral(p[0], p[1], TRI, z, R0) == pytest.approx(
        _polar_reference(p, TRI, z), rel=1e-8)
    # 2D: a foot 0.3 before a segment, the same
    from scipy import integrate
    ref = integrate.quad(lambda s: float(g(math.sqrt(z * z + s * s))), 0.3,
                         math.sqrt(1.0 - z * z), epsrel=1e-13, epsabs=0.0)[0]
    assert segment_integral(-0.3, 1.0, z, R0) == pytest.approx(ref, rel=1e-10)


def test_no_contact_where_the_disc_misses_the_facet():
    """Beside a facet, within r0 of its plane but farther than the cut-off
    from the facet itself: exactly nothing (no round-off contacts)."""
    assert triangle_integral(2.5, 0.3, TRI, 0.5, R0) == 0.0
    assert triangle_integral(-1.0, 2.5, TRI, 0.2, R0) == 0.0


def test_tilted_facets_in_the_cell_list():
    """Randomly tilted triangles, some far larger than the reach, and
    points about them: the cell list's forces are every facet's, and its
    size is the facets' slabs, not their boxes."""
    rng = np.random.default_rng(5)
    c = rng.uniform(0.0, 1.0, (40, 1, 3))
    tris = c + rng.normal(scale=0.3, size=(40, 3, 3))
    nrm = np.cross(tris[:, 1] - tris[:, 0], tris[:, 2] - tris[:, 0])
    nrm /= np.linalg.norm(nrm, axis=1)[:, None]
    r0 = 0.05
    x = rng.uniform(-0.5, 1.5, (20000, 3))
    v = -np.einsum("kc->kc", np.ones_like(x))          # approaching every +z facet half
    o, n, e, q = (np.ascontiguousarray(a) for a in frames(tris, nrm))
    grid = cell_list(tris, n, r0)
    F = facet_forces(x, v, np.ones(len(x)), *grid, o, n, e, q, r0, 1.0, 1.0, False, False)[0]
    ref = _brute_forces(x, v, tris, nrm, r0, switch=False)
    assert np.abs(ref).sum() > 0.0
    np.testing.assert_allclose(F, ref, rtol=1e-12, atol=1e-14 * np.abs(ref).max())
    # the listed cells are those near the facets' planes
    boxes = np.prod(np.floor((tris.max(1) - tris.min(1)) / r0) + 3, axis=1).sum()
    assert len(grid[5]) < 0.5 * boxes


def test_degenerate_facets_push_nothing():
    from gsph.wall_facets import usable
    tris = np.array([TRI_3D, [[0, 0, 0], [0, 0, 0], [1, 0, 0]], TRI_3D])
    nrm = np.array([[0, 0, 1.0], [0, 0, 1.0], [0, 0, 0.0]])
    v, n = usable(tris, nrm, 3)
    assert len(v) == 1 and np.array_equal(v[0], TRI_3D)


TRI_3D = np.array([[0.0, 0.0, 0.0], [1.3, 0.2, 0.0], [0.4, 0.9, 0.0]])
