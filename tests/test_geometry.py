"""Geometry from polygons and polylines (gsph.geometry, gsph.facets,
gsph.case_api): the lattice fill, the wall particles' normals, the ghost
nodes behind walls at any angle, and the refusals of bad geometry, each
through the driver (exit 2, one line naming the case file)."""
import json

import h5py
import numpy as np
import pytest
import shapely

from conftest import run_gsph
from gsph import case_api, facets, geometry, mirror, options
from gsph.case import GeometryError, wall_gap

QUIET = ("-gsph_monitor_every", "-1", "-gsph_png", "0")
TANK = [(0.0, 0.6), (0.0, 0.0), (1.0, 0.0), (1.0, 0.6)]
WATER = [(0.0, 0.0), (1.0, 0.0), (1.0, 0.5), (0.0, 0.5)]
BLOCK = [(0.3, 0.0), (0.5, 0.0), (0.5, 0.15), (0.3, 0.15)]
# a tank whose right side slopes at 30 degrees from the vertical
SLOPE = [(0.0, 0.6), (0.0, 0.0), (1.0, 0.0), (1.0 + 0.6 * np.tan(np.pi / 6), 0.6)]
SLOPED_WATER = [(0.0, 0.0), (1.0, 0.0), (1.0 + 0.5 * np.tan(np.pi / 6), 0.5), (0.0, 0.5)]


@pytest.fixture
def opts():
    return options.read()


def test_fill_is_inside_at_the_gap_and_as_many_as_the_area_says():
    geo = geometry.build([SLOPED_WATER], [SLOPE], [BLOCK])
    dx, gap = 0.02, 0.0182
    x = geometry.fill(geo, dx, gap)
    assert shapely.contains_xy(geo.region, x[:, 0], x[:, 1]).all()
    assert shapely.distance(geo.solid_lines, shapely.points(x)).min() >= gap * (1 - 1e-9)
    # the lattice's spacing, and the area less the band the gap leaves
    assert np.allclose(np.diff(np.unique(np.round(x[:, 1], 9))), dx)
    assert 0.85 * geometry.fill_count(geo, dx) < len(x) <= geometry.fill_count(geo, dx)


def test_wall_normals_point_into_the_fluid():
    geo = geometry.build([WATER], [TANK], [BLOCK])
    wx, wn = geometry.wall_particles(geo, 0.01)
    probe = wx + 0.004 * wn
    inside_tank = shapely.contains_xy(shapely.Polygon(TANK).buffer(1e-9), probe[:, 0],
                                      probe[:, 1])
    in_block = shapely.contains_xy(shapely.Polygon(BLOCK).buffer(-1e-9), probe[:, 0], probe[:, 1])
    assert inside_tank.all() and not in_block.any()
    assert not ((wx[:, 1] == 0.0) & (wn[:, 1] < 0)).any()     # none under the block
    assert np.allclose(np.hypot(*wn.T), 1.0)
    # walked the other way round, the same sides
    geo_r = geometry.build([WATER], [TANK[::-1]], [BLOCK[::-1]])
    wx_r, wn_r = geometry.wall_particles(geo_r, 0.01)
    probe = wx_r + 0.004 * wn_r
    assert shapely.contains_xy(shapely.Polygon(TANK).buffer(1e-9), probe[:, 0], probe[:, 1]).all()
    assert not shapely.contains_xy(shapely.Polygon(BLOCK).buffer(-1e-9), probe[:, 0],
                                   probe[:, 1]).any()
    mid = np.abs(wx[:, 1] - 0.3) < 0.1        # the side walls' middles
    assert np.allclose(np.abs(wn[mid, 0]), 1.0)


def _ghosts(geo, dx, gap, reach):
    x = geometry.fill(geo, dx, gap)
    fc = facets.Facets(geo, x, dx, gap)
    x = fc.pushed_out(x, 0.25 * dx)
    groups = mirror.groups(fc.planes, fc.corners, x, reach, fc.keep)
    g = mirror.reflect_points(fc.planes, groups, x)
    w = fc.keep(g, [(c, len(i)) for i, c in groups])
    return x, fc, g, w


def test_rectangular_tank_ghosts_are_the_box_reflections():
    """On a box tank the facets are the integration boundary dx/2 outside
    the first rows, the corners pairs, and every ghost a whole one on the
    lattice continued, none twice."""
    geo = geometry.build([WATER], [TANK])
    dx, gap = 0.02, 0.0182
    x, fc, g, w = _ghosts(geo, dx, gap, 0.1)
    assert len(fc.corners) == 2 and not fc.unsupported and not fc.reflex
    assert np.allclose(w, 1.0)
    assert np.allclose(fc.a[1], (gap - dx / 2, gap - dx / 2))       # the floor's facet
    lattice = (g - gap) / dx                   # the fluid's lattice continued
    assert np.allclose(lattice, np.round(lattice), atol=1e-9)
    assert len(np.unique(np.round(g / dx, 6), axis=0)) == len(g)


def test_ghosts_fill_behind_walls_once_at_any_angle():
    """Behind a sloped wall, a block's reflex corners and a tank's feet, the
    kept ghosts' weights sum to one wherever two coincide, none lies on the
    fluid's side of its nearest facet, and the ghosts' density behind the
    walls is the fluid's (one per dx^2 within the band a support deep)."""
    geo = geometry.build([SLOPED_WATER], [SLOPE], [BLOCK])
    dx, gap = 0.02, 0.0182
    x, fc, g, w = _ghosts(geo, dx, gap, 0.104)
    assert fc.reflex and len(fc.corners) == 3 and not fc.unsupported
    key = np.round(g / (1e-6 * dx)).astype(np.int64)
    _, inv = np.unique(key, axis=0, return_inverse=True)
    total = np.bincount(inv.ravel(), weights=w)
    assert total.max() <= 1.0 + 1e-12
    # behind the floor between the block and the slope's foot, 2 dx deep:
    band = (g[:, 0] > 0.6) & (g[:, 0] < 0.9) & (g[:, 1] < fc.a[5][1]) \
        & (g[:, 1] > fc.a[5][1] - 2 * dx)
    assert w[band].sum() == pytest.approx(0.3 * 2 * dx / dx ** 2, rel=0.05)
    # behind the slope, a band 2 dx deep along its lower half
    n, a = fc.n[6], fc.a[6]
    r = g - a
    d, t = r @ n, r @ fc.t[6]
    band = (d < 0) & (d > -2 * dx) & (t > 0.05) & (t < 0.3)
    assert w[band].sum() == pytest.approx(0.25 * 2 * dx / dx ** 2, rel=0.1)


def test_volumes_fill_the_fluid_to_the_facets(opts):
    """The particles' volumes (Voronoi cells among them and their ghosts)
    add up to the area within the facets below the free surface; on the
    lattice away from the slope each is dx^2."""
    case = case_api.tank_case(opts, name="t", spacing=0.02, fluid=[SLOPED_WATER],
                              walls=[SLOPE], obstacles=[BLOCK])
    vol = case.fluid_mass / case.fluid_density
    ring = [p[0] for p in case.mirror_planes]
    last = case.mirror_planes[-1]
    tangent = -np.array([-last[1][1], last[1][0]])
    ring.append(tuple(np.array(last[0]) - last[2][0] * tangent))
    surface = case.fluid_position[:, 1].max() + 0.01
    inner = shapely.Polygon(ring).intersection(shapely.box(-1, -1, 3, surface))
    assert vol.sum() == pytest.approx(inner.area, rel=2e-3)
    far = case.fluid_position[:, 0] < 0.25
    assert np.allclose(vol[far], case.dx ** 2)
    assert vol.min() > 0.5 * case.dx ** 2 and vol.max() < 1.5 * case.dx ** 2


def test_derived_constants(opts):
    case = case_api.tank_case(opts, name="t", spacing=0.02, fluid=[WATER], walls=[TANK])
    gap = wall_gap(opts, 0.02)
    depth = case.height_scale           # the top row (the last below 0.5 m) + dx/2
    assert depth == pytest.approx(gap + 24 * 0.02 + 0.01)
    assert case.fluid_position[:, 1].min() == pytest.approx(gap)
    assert case.c0 == pytest.approx(10 * np.sqrt(9.81 * depth))
    rho = case.fluid_density  # hydrostatic: the Tait pressure is rho0 g (surface - y)
    kappa = 1000.0 * case.c0 ** 2 / opts["gamma"]
    assert np.allclose(kappa * ((rho / 1000.0) ** opts["gamma"] - 1),
                       1000.0 * 9.81 * (depth - case.fluid_position[:, 1]))
    assert np.allclose(case.fluid_mass, rho * 0.02 ** 2)
    fast = case_api.tank_case(opts, name="t", spacing=0.02, fluid=[WATER], walls=[TANK],
                              speed=5.0)
    assert fast.c0 == pytest.approx(50.0)
    n = case_api.particle_count(opts, spacing=0.02, fluid=[WATER], walls=[TANK])
    built = len(case.fluid_position) + len(case.wall_position) + len(case.fixed_position)
    assert 0.8 * built < n < 1.5 * built


def test_large_domain_warns():
    geo = geometry.build([[(0, 0), (500, 0), (500, 200), (0, 200)]])
    assert "are its coordinates in metres" in geometry.large_domain_warning(geo)
    assert geometry.large_domain_warning(geometry.build([WATER], [TANK])) is None


CASE = """from gsph import case_api
SPEC = dict(name="bad", spacing={spacing}, fluid={fluid}, walls={walls}, obstacles={obstacles},
            end_time=0.01, output_every=0.01)
def setup(opts):
    return case_api.tank_case(opts, **SPEC)
"""


@pytest.mark.parametrize("spec, words", [
    (dict(fluid=[WATER, [(0.5, 0.1), (0.9, 0.1), (0.9, 0.4), (0.5, 0.4)]]),
     "fluid regions 0 and 1 overlap (0.12 m^2 in both)"),
    (dict(fluid=[[(0.0, 0.0), (1.5, 0.0), (1.5, 0.5), (0.0, 0.5)]]),
     "fluid region 0 lies outside every wall (0.25 m^2 of its 0.75 m^2)"),
    (dict(walls=[TANK, [(0.5, 0.6), (0.5, 0.1)]]),
     "wall 1 crosses the fluid (0.4 m of it inside a fluid region)"),
    (dict(walls=[TANK, [(0.2, 0.55), (0.8, 0.55)]]),
     "-gsph_wall_nodes freeslip: wall 1 is one segment, which closes no polygon"),
    (dict(fluid=[[(0.1, 0.1), (0.9, 0.4), (0.9, 0.1), (0.1, 0.4)]]),
     "fluid region 0: not a simple polygon (Self-intersection"),
    (dict(obstacles=[[(2.0, 0.1), (2.2, 0.1), (2.2, 0.3)]]),
     "obstacle 0 does not reach into any fluid region"),
    (dict(walls=[[(0.0, 0.6), (0.3, 0.0), (0.6, 0.6)]],
          fluid=[[(0.3, 0.0), (0.55, 0.5), (0.05, 0.5)]]),
     "-gsph_wall_nodes freeslip: the walls meet at 53.13 degrees in the fluid at "
     "(0.3, 0) m"),
    (dict(fluid=[[(0, 0), (1000, 0), (1000, 500), (0, 500)]],
          walls=[[(0, 600), (0, 0), (1000, 0), (1000, 600)]], spacing=0.001),
     "particles, an estimated"),
])
def test_bad_geometry_is_refused(tmp_path, spec, words):
    full = dict(fluid=[WATER], walls=[TANK], obstacles=[], spacing=0.02)
    full.update(spec)
    path = tmp_path / "bad_tank.py"
    path.write_text(CASE.format(**full))
    proc = run_gsph("-gsph_case", path, "-gsph_output_dir", tmp_path / "out", *QUIET,
                    check=False)
    assert proc.returncode == 2 and words in proc.stderr, proc.stderr
    assert "Traceback" not in proc.stderr and len(proc.stderr.strip().splitlines()) == 1
    assert f"-gsph_case {str(path)!r}: " in proc.stderr and not (tmp_path / "out").exists()
    if "estimated" in words:
        assert "are the coordinates in metres" in proc.stderr


def test_narrow_corner_runs_with_lennard_jones_walls_alone(tmp_path):
    """The corner the ghosts refuse is served by -gsph_wall_nodes none."""
    path = tmp_path / "vee.py"
    path.write_text(CASE.format(spacing=0.02, fluid=[[(0.3, 0.0), (0.55, 0.5), (0.05, 0.5)]],
                                walls=[[(0.0, 0.6), (0.3, 0.0), (0.6, 0.6)]], obstacles=[]))
    run_gsph("-gsph_case", path, "-gsph_wall_nodes", "none", "-ts_max_steps", "5",
             "-gsph_output_dir", tmp_path / "out", *QUIET)
    assert (tmp_path / "out" / "summary.json").exists()


def test_geometry_errors_name_the_part():
    with pytest.raises(GeometryError, match="fluid region 0: needs at least 3"):
        geometry.build([[(0, 0), (1, 1)]])
    with pytest.raises(GeometryError, match="wall 0: crosses itself"):
        geometry.build([WATER], [[(0, 0), (1, 1), (1, 0), (0, 1)]])
    with pytest.raises(GeometryError, match="no fluid region given"):
        geometry.build([])


def test_tank_with_a_block_stays_at_rest(tmp_path):
    """Ghost nodes round a block's reflex corners and feet: the tank at rest
    keeps its raw pressures within 0.5 % RMS of rho0 g H of rho0 g (H - y)
    and its speeds below 0.1 % of sqrt(g H) (0.17 % and 0.04 % at 0.1 s,
    as the box tank without the block)."""
    path = tmp_path / "block.py"
    path.write_text(CASE.format(spacing=0.02, fluid=[WATER], walls=[TANK], obstacles=[BLOCK])
                    .replace("end_time=0.01", "end_time=0.1"))
    run_gsph("-gsph_case", path, "-gsph_output_dir", tmp_path / "out", *QUIET)
    s = json.loads((tmp_path / "out" / "summary.json").read_text())
    with h5py.File(tmp_path / "out" / "particles_0010.h5") as f:
        fl = f["kind"][:] == 0
        y, p = f["position"][:][fl, 1], f["pressure"][:][fl]
    dev = p - 1000.0 * 9.81 * (s["surface"] - y)
    rms = np.sqrt(np.mean(dev ** 2)) / (1000.0 * 9.81 * s["depth"])
    assert rms == pytest.approx(s["error"], rel=1e-9) and rms < 0.005, rms
    assert s["max_speed_over_sqrt_gH"] < 0.001, s["max_speed_over_sqrt_gH"]


# ------------------------------------------------------------------ 3D meshes
def _cylinder_stl(path, open_side=False):
    import trimesh
    m = trimesh.creation.cylinder(radius=0.1, height=0.3, sections=16)
    m.apply_translation([0.0, 0.0, 0.15])
    if open_side:
        m = trimesh.Trimesh(m.vertices, m.faces[1:], process=False)
    m.export(path)
    return path


def _ell_stl(path):
    """An L-shaped prism: a concave vertical edge, which ghost nodes do not serve."""
    import trimesh
    ell = np.array([(0, 0), (0.3, 0), (0.3, 0.1), (0.1, 0.1), (0.1, 0.3), (0, 0.3)])
    trimesh.creation.extrude_triangulation(ell, [(0, 1, 2), (0, 2, 3), (0, 3, 4), (0, 4, 5)],
                                           0.3).export(path)
    return path


def test_mesh_fill_and_walls(tmp_path, opts):
    from gsph import geometry3d
    mesh = geometry3d.load(_cylinder_stl(tmp_path / "c.stl"), "tank")
    inside = geometry3d.winding_number(mesh, [[0, 0, 0.1], [0.09, 0, 0.2], [0.2, 0, 0.1],
                                              [0, 0, 0.31]])
    assert np.allclose(inside, [1, 1, 0, 0], atol=1e-9)
    wx, wn = geometry3d.wall_particles(mesh, 0.01)
    assert len(wx) == pytest.approx(mesh.area / 0.01 ** 2, rel=0.3)
    probe = wx + 0.005 * wn                     # the normals point into the tank
    assert (geometry3d.winding_number(mesh, probe) > 0.5).all()
    case = case_api.tank_case_3d(opts, name="c", spacing=0.02, tank=tmp_path / "c.stl",
                                 level=0.2)
    x = case.fluid_position
    assert case.dim == 3 and x[:, 2].max() < 0.2 and np.hypot(x[:, 0], x[:, 1]).max() < 0.1
    assert case.c0 == pytest.approx(10 * np.sqrt(9.81 * case.height_scale))
    n = case_api.tank_particle_count_3d(opts, spacing=0.02, tank=tmp_path / "c.stl", level=0.2)
    assert 0.7 < n / (len(x) + len(case.wall_position) + len(case.fixed_position)) < 1.5


@pytest.mark.parametrize("make, extra, words", [
    (lambda p: _cylinder_stl(p, open_side=True), (),
     "an open mesh (3 edges on one triangle only): a fluid region or tank must be closed"),
    (lambda p: p.write_text("solid nothing\nendsolid nothing\n") and p, (), "has no triangles"),
    (lambda p: _ell_stl(p), ("-gsph_wall_nodes", "freeslip"),
     "-gsph_wall_nodes freeslip: the walls meet at 270 degrees in the fluid at (0.1, 0.1, "),
])
def test_bad_mesh_is_refused(tmp_path, make, extra, words):
    stl = make(tmp_path / "tank.stl")
    path = tmp_path / "mesh_case.py"
    path.write_text("from gsph import case_api\n"
                    f"def setup(opts):\n    return case_api.tank_case_3d(opts, name='m', "
                    f"spacing=0.02, tank={str(stl)!r}, level=0.2, end_time=0.01)\n")
    proc = run_gsph("-gsph_case", path, "-gsph_output_dir", tmp_path / "out", *extra, *QUIET,
                    check=False)
    assert proc.returncode == 2 and words in proc.stderr, proc.stderr
    assert "Traceback" not in proc.stderr and len(proc.stderr.strip().splitlines()) == 1
    assert f"-gsph_case {str(path)!r}: " in proc.stderr
