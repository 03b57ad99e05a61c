"""gsph.facets3d: ghost nodes behind the facets of a mesh tank, each point
behind the walls mirrored once (the nearest-facet rule of gsph.facets in 3D)."""
import numpy as np
import pytest
import trimesh
from scipy.spatial import cKDTree

from gsph import case_api, options
from gsph.case import GeometryError
from gsph.facets3d import lattice_plane_spacing


@pytest.fixture
def opts():
    o = options.read()
    o["wall_nodes"] = "freeslip"
    return o


def test_lattice_plane_spacing():
    dx = 0.02
    assert lattice_plane_spacing((0.0, 0.0, -1.0), dx) == pytest.approx(dx)
    assert lattice_plane_spacing(np.array([1.0, 1.0, 0.0]) / np.sqrt(2), dx) == \
        pytest.approx(dx / np.sqrt(2))
    assert lattice_plane_spacing(np.array([1.0, -2.0, 2.0]) / 3.0, dx) == pytest.approx(dx / 3)
    assert lattice_plane_spacing((np.cos(0.1), np.sin(0.1), 0.0), dx) == 0.0


def _box(lx, ly, lz):
    m = trimesh.creation.box(extents=(lx, ly, lz))
    m.apply_translation([lx / 2, ly / 2, lz / 2])
    return m


def test_a_box_mesh_continues_the_lattice_behind_every_wall_edge_and_corner(opts):
    """The box's facets at the particles' cells' edge: the ghosts are the
    lattice behind the walls, each point once, every one within a support
    of the fluid there (behind the faces, the eight lower edges and vertical
    edges and the four lower corners: chains of one, two and three planes)."""
    case = case_api.tank_case_3d(opts, name="box", spacing=0.02, tank=_box(0.2, 0.16, 0.3),
                                 level=0.12)
    x, g, dx = case.fluid_position, case.fixed_position, case.dx
    o = x.min(0)
    steps = (g - o) / dx
    assert np.abs(steps - np.round(steps)).max() < 1e-9              # on the lattice
    keys = {tuple(k) for k in np.round(steps).astype(int)}
    assert len(keys) == len(g)                                        # each once
    assert cKDTree(x).query(g)[0].min() > 0.99 * dx                   # none in the fluid
    hi = x.max(0)
    # every lattice point behind the walls (not above the fluid) within a support
    # of a particle is a ghost
    cutoff = 2.0 * opts["hdx"] * dx
    rng = [np.arange(np.floor((o[k] - 3 * cutoff - o[k]) / dx),
                     np.ceil((hi[k] + 3 * cutoff - o[k]) / dx) + 1) for k in range(3)]
    lat = o + dx * np.stack(np.meshgrid(*rng, indexing="ij"), -1).reshape(-1, 3)
    outside = ((lat < o - 1e-9) | (lat > hi + 1e-9))[:, :2].any(1) | (lat[:, 2] < o[2] - 1e-9)
    outside &= lat[:, 2] <= hi[2] + 1e-9
    need = lat[outside & (cKDTree(x).query(lat)[0] < cutoff)]
    got = cKDTree(g).query(need)[0]
    assert got.max() < 1e-9 * dx, f"{int((got > 1e-9 * dx).sum())} of {len(need)} missing"
    assert {len(c) for c in case.mirror_corners} == {2, 3}


def test_a_cylinder_mesh_fills_its_band_once_and_keeps_the_fluid_in_front(opts):
    m = trimesh.creation.cylinder(radius=0.1, height=0.3, sections=32)
    m.apply_translation([0.0, 0.0, 0.15])
    case = case_api.tank_case_3d(opts, name="cyl", spacing=0.02, tank=m, level=0.2)
    x, g, dx = case.fluid_position, case.fixed_position, case.dx
    fc = case.mirror_keep
    depth = -((x[:, None, :] - fc.point[None]) * fc.n).sum(2)
    assert depth.max() <= -0.25 * dx + 1e-12            # every particle a quarter dx in front
    assert (fc.owner(g) >= 0).all()                     # every ghost behind the walls
    assert cKDTree(x).query(g)[0].min() > 0.45 * dx
    # no hole in the band: every point behind the walls within a support of
    # the fluid (below its top) has a ghost within a spacing (the lattice's
    # widest empty sphere is sqrt(3)/2 dx; the reflections across two facets
    # meet unevenly at their split)
    cutoff = 2.0 * opts["hdx"] * dx
    lo, hi = g.min(0), g.max(0)
    p = lo + (hi - lo) * np.random.default_rng(1).random((100000, 3))
    band = (cKDTree(x).query(p)[0] < cutoff) & (fc.owner(p) >= 0) & (p[:, 2] < x[:, 2].max())
    assert band.sum() > 10000
    assert cKDTree(g).query(p[band])[0].max() < 1.2 * dx
    # a 90-degree edge between the floor and each side, served by their pair
    assert len(case.mirror_corners) == 32 and all(len(c) == 2 for c in case.mirror_corners)


def test_a_concave_edge_is_refused(opts):
    ell = np.array([(0, 0), (0.3, 0), (0.3, 0.1), (0.1, 0.1), (0.1, 0.3), (0, 0.3)])
    m = trimesh.creation.extrude_triangulation(ell, [(0, 1, 2), (0, 2, 3), (0, 3, 4),
                                                     (0, 4, 5)], 0.3)
    with pytest.raises(GeometryError, match="the walls meet at 270 degrees in the fluid at"):
        case_api.tank_case_3d(opts, name="ell", spacing=0.02, tank=m, level=0.2)
    # and the fluid of one leg lies behind the other leg's inner wall, which the
    # rule also tells (a concave edge between facets no particle is near)
    from gsph import geometry3d
    from gsph.facets3d import MeshFacets
    x = geometry3d.fill(m, 0.02, 0.02, 0.2, np.zeros((0, 3)))
    fc = MeshFacets(m, x, 0.02, 0.02)
    assert fc.behind is not None and fc.unsupported


def test_a_box_mesh_tank_is_at_rest_with_its_ghosts(tmp_path):
    """The box as a mesh, its ghosts the lattice behind its facets: the raw
    pressures stay within 1 % RMS of rho0 g (H - z) and the speeds under
    0.1 % of sqrt(gH) (the at-rest targets of the issue on arbitrary walls)."""
    import json

    from conftest import run_gsph
    _box(0.12, 0.1, 0.2).export(tmp_path / "box.stl")
    (tmp_path / "box_case.py").write_text(
        "from gsph import case_api\nDIMENSION = 3\n"
        "def setup(opts):\n    return case_api.tank_case_3d(opts, name='box', spacing=0.02, "
        f"tank={str(tmp_path / 'box.stl')!r}, level=0.12, end_time=0.05, "
        "output_every=0.05)\n")
    run_gsph("-gsph_case", tmp_path / "box_case.py", "-gsph_output_dir", tmp_path / "out",
             "-gsph_monitor_every", "-1", "-gsph_png", "0")
    s = json.load(open(tmp_path / "out" / "summary.json"))
    assert s["final_time"] == pytest.approx(0.05)
    assert s["error"] < 0.01 and s["max_speed_over_sqrt_gH"] < 0.001, s


def test_the_compiled_grouping_is_the_generic_one(opts):
    """MeshFacets.groups (one compiled pass) gives gsph.mirror.groups' groups
    with the rule applied to each reflection, chain by chain."""
    from gsph import mirror
    m = trimesh.creation.cylinder(radius=0.1, height=0.3, sections=16)
    m.apply_translation([0.0, 0.0, 0.15])
    case = case_api.tank_case_3d(opts, name="cyl", spacing=0.02, tank=m, level=0.2)
    fc, x = case.mirror_keep, case.fluid_position
    x = x + 0.003 * np.random.default_rng(2).standard_normal(x.shape)   # off the lattice
    reach = 4.0 * opts["hdx"] * case.dx
    fast = fc.groups(x, reach)
    slow = mirror.groups(fc.planes, fc.corners, x, reach, lambda g, c: fc.keep(g, c))
    assert [c for _, c in fast] == [c for _, c in slow]
    assert all(np.array_equal(a, b) for (a, _), (b, _) in zip(fast, slow))
    assert sum(len(a) for a, _ in fast) > len(x)
