"""Boundary nodes in 3D (gsph.boundary, gsph.walls3d): the mirror points of
a box tank are the reflections across each wall, edge and corner a particle
is near; the free-slip and no-slip extensions; the 3D three-pass forces
against the fused nodal pass; the 2D mirror points as they were; the 3D
hydrostatic tank at rest through the driver."""
import itertools
import json
import os
from types import SimpleNamespace

import numpy as np

from conftest import run_gsph
from gsph import fluid
from gsph.boundary import BoundaryNodes
from gsph.generated.forces3 import galerkin_forces_materials as galerkin_forces_materials3
from gsph.kernels import KERNELS
from gsph.neighbors import neighbor_lists as neighbor_lists3
from gsph.generated.nodal3 import nodal_pass as nodal_pass3
from gsph.walls import tank_boundary_nodes
from gsph.walls3d import box_tank_boundary_nodes, box_tank_nodes_count, lattice3

GAMMA = 7.0
KAPPA = 2.0e5
G3 = (0.0, 0.0, -9.81)
# the box: L x W x 1.2 H, fluid H deep, first particles dx/2 from the walls
L, W, H, DX, HDX = 0.8, 0.7, 0.4, 0.1, 1.3
REACH = 2.0 * HDX * DX


def box_nodes(mode="freeslip"):
    nb = box_tank_boundary_nodes(L, W, 1.2 * H, DX, 0.5 * DX, HDX)
    case = SimpleNamespace(dx=DX, fixed_velocity=None, **nb)
    return BoundaryNodes(case, mode, len(nb["fixed_position"]), 1000.0, KAPPA, GAMMA, G3,
                         dim=3), nb


def reflect(x, axis, plane):
    y = np.array(x, dtype=float)
    y[axis] = 2.0 * plane - y[axis]
    return y


def test_box_mirror_points_are_the_reflections_across_walls_edges_and_corners():
    """Each particle's images are its reflections across every non-empty set
    of the walls it is within the support of (one wall, an edge of two, a
    corner of three), each once; densities carry rho0 g.(x_g - x_i)."""
    b, nb = box_nodes()
    assert len(nb["fixed_position"]) == box_tank_nodes_count(L, W, 1.2 * H, DX, 0.5 * DX,
                                                             HDX)
    x = lattice3((0.0, 0.0, 0.0), (L, W, H), DX)
    rng = np.random.default_rng(3)
    rho = 1000.0 + rng.uniform(0.0, 3.0, len(x))
    mass = rho * DX ** 3
    xg, wg, rg, src = b.mirror_points(x, rho, mass, np.full(len(x), 1000.0),
                                      np.full(len(x), KAPPA), REACH)
    walls = [(0, 0.0), (0, L), (1, 0.0), (1, W), (2, 0.0)]     # (axis, plane)
    expected = 0
    for i, xi in enumerate(x):
        near = [w for w in walls if abs(xi[w[0]] - w[1]) < REACH]
        want = []
        for r in range(1, len(near) + 1):
            for s in itertools.combinations(near, r):
                y = xi
                for axis, plane in s:
                    y = reflect(y, axis, plane)
                want.append(y)
        got = xg[src == i]
        expected += len(want)
        assert len(got) == len(want), (xi, got, want)
        if not want:
            continue
        key = lambda a: np.lexsort(np.asarray(a).T[::-1])
        np.testing.assert_allclose(np.asarray(got)[key(got)],
                                   np.asarray(want)[key(want)], atol=1e-12)
    assert len(xg) == expected
    # 8 x 7 x 4 particles, reach 2.6 dx: 3 rows near each wall, none near two
    # opposite walls
    assert (src == 0).sum() == 7                          # a bottom corner: 3 + 3 + 1
    np.testing.assert_allclose(wg, DX ** 3)
    p = fluid.tait_pressure(rho[src], 1000.0, KAPPA, GAMMA)
    pg = fluid.tait_pressure(rg, 1000.0, KAPPA, GAMMA)
    np.testing.assert_allclose(pg - p, 1000.0 * -9.81 * (xg[:, 2] - x[src, 2]),
                               rtol=1e-8, atol=1e-6)


def test_box_nodes_mirror_across_the_walls_they_are_behind():
    b, nb = box_nodes()
    xd, xm = nb["fixed_position"], nb["fixed_mirror"]
    lo, hi = np.zeros(3), np.array([L, W, np.inf])
    behind = (xd < lo) | (xd > hi)
    assert behind.any(1).all()
    np.testing.assert_allclose(np.where(behind, np.where(xd < lo, -xd, 2 * hi - xd), xd), xm,
                               atol=1e-12)
    # the mirror points lie in the fluid
    assert ((xm > 0) & (xm < np.array([L, W, 1.2 * H]))).all()
    counts = behind.sum(1)
    assert set(counts) == {1, 2, 3}
    np.testing.assert_array_equal((np.abs(nb["fixed_normals"]).sum(2) > 0).sum(1), counts)


def test_extensions_reflect_per_wall():
    """Free slip: the velocity's component normal to each wall a node is
    behind changes sign, the others stay; no slip: -v behind a wall, +v
    behind an edge (odd twice), -v behind a corner (odd three times)."""
    rng = np.random.default_rng(0)
    for mode in ("freeslip", "noslip"):
        b, nb = box_nodes(mode)
        xd = nb["fixed_position"]
        behind = (xd < 0.0) | (xd > np.array([L, W, np.inf]))
        vm = rng.normal(size=xd.shape)
        b._extend(vm)
        if mode == "freeslip":
            want = np.where(behind, -vm, vm)
        else:
            odd = behind.sum(1) % 2 == 1
            want = np.where(odd[:, None], -vm, vm)
        np.testing.assert_allclose(b.v, want, atol=1e-15)


def test_forces3_equal_the_fused_nodal_pass_at_the_particles():
    """With the particles as quadrature points (weights M/rho) and their own
    shape functions, the three-pass forces, row sums and pressures are the
    fused pass's."""
    g = np.arange(7) * 0.1
    X, Y, Z = np.meshgrid(g, g, g, indexing="ij")
    rng = np.random.default_rng(2)
    xs = np.stack([X, Y, Z], -1).reshape(-1, 3) + 0.01 * rng.uniform(-1, 1, (len(g) ** 3, 3))
    n = len(xs)
    vol = 1e-3 * (1 + 0.1 * rng.uniform(-1, 1, n))
    v = rng.normal(size=(n, 3))
    rho = 1000.0 + rng.uniform(-5, 5, n)
    r0q, kq, muq = np.full(n, 1000.0), np.full(n, KAPPA), np.full(n, 0.05)
    h = 0.13
    ip, ind = neighbor_lists3(xs, xs, 2 * h, False)
    sf, f, lumped, pq, *_ = nodal_pass3(xs, vol, ip, ind, h, KERNELS["cubic"], "mls",
                                        "rkpm", 1e6, v, rho, r0q, kq, GAMMA, muq,
                                        (0.3, -0.2, -9.81), 0.01, 50.0, gradients=True)
    f3, l3, p3 = galerkin_forces_materials3(sf.indptr, sf.indices, sf.N, sf.dNx, sf.dNy,
                                            sf.dNz, vol, rho, v, r0q, kq, GAMMA, muq, 0.3,
                                            -0.2, -9.81, n, 0.01, 50.0)
    scale = np.abs(f).max()
    assert scale > 0
    np.testing.assert_allclose(f3, f, rtol=0, atol=1e-12 * scale)
    np.testing.assert_allclose(l3, lumped, rtol=1e-13)
    np.testing.assert_allclose(p3, pq, rtol=1e-13)


# the 2D tank's mirror points computed by the 2D code before it took 3D planes
XG2 = [[-2.7755575615628914e-17, 0.1], [-0.2, 0.17], [-0.4, 0.5], [-0.020000000000000018, 0.8],
       [0.1, -2.7755575615628914e-17], [0.3, -0.07000000000000003],
       [0.9, -0.020000000000000018], [0.5, -0.4], [0.9999999999999999, 0.12], [1.4, 0.5],
       [0.9699999999999999, 0.6], [-2.7755575615628914e-17, -2.7755575615628914e-17],
       [-0.2, -0.07000000000000003], [-0.4, -0.4], [0.9999999999999999, -0.020000000000000018],
       [1.4, -0.4]]
RG2 = [1000.9999999999999, 1000.5, 999.0000000000001, 1000.1, 1001.6950750589086,
       1002.1683091346232, 1002.9665086426558, 1005.2267491671521, 1002.0, 999.0000000000001,
       1000.7000000000002, 1001.6950750589086, 1002.1683091346232, 1005.2267491671521,
       1002.9665086426558, 1005.2267491671521]
SRC2 = [0, 1, 3, 4, 0, 1, 2, 3, 2, 3, 5, 0, 1, 3, 2, 3]


def test_2d_mirror_points_unchanged():
    nb = tank_boundary_nodes(1.0, 1.2, 0.2, 0.15, 1.3)
    case = SimpleNamespace(dx=0.2, fixed_velocity=None, **nb)
    b = BoundaryNodes(case, "freeslip", len(nb["fixed_position"]), 1000.0, KAPPA, GAMMA,
                      (0.0, -9.81))
    x = np.array([[0.1, 0.1], [0.3, 0.17], [0.9, 0.12], [0.5, 0.5], [0.12, 0.8], [0.93, 0.6]])
    rho = np.array([1001.0, 1000.5, 1002.0, 999.0, 1000.1, 1000.7])
    xg, wg, rg, src = b.mirror_points(x, rho, rho * 0.04, np.full(6, 1000.0),
                                      np.full(6, KAPPA), 0.52)
    assert xg.tolist() == XG2
    # to round-off: the compiled density rounds by an ulp differently on
    # other processors
    np.testing.assert_allclose(rg, RG2, rtol=1e-15, atol=0)
    assert src.tolist() == SRC2
    assert wg.tolist() == [0.04] * 16


def test_hydrostatic_3d_at_rest_with_boundary_nodes(tmp_path):
    """Half resolution (nz 8) to 0.3 s (the default end, 1 s, runs in the
    long lane), free-slip boundary nodes: measured pressure RMS 0.59 % of
    rho0 g H and max speed 1.86 % of sqrt(gH), the largest at the free
    surface (to 1 s: 0.64 % and 1.36 %; without the nodes,
    -gsph_wall_nodes none, to 1 s: 71 % and 40 %)."""
    run_gsph("-gsph_case", "hydrostatic_3d", "-gsph_resolution", "0.5", "-ts_max_time",
             "0.3", "-gsph_output_dir", tmp_path, "-gsph_png", "0", "-gsph_monitor_every",
             "-1")
    with open(os.path.join(tmp_path, "summary.json")) as fh:
        s = json.load(fh)
    assert s["n_fixed"] > 0
    assert s["pressure_rms_relative"] < 0.01
    assert s["max_speed"] < 0.025 * s["sqrt_gH"]
