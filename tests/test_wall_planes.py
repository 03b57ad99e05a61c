"""Lennard-Jones walls from the walls' planes (gsph/wall_planes.py): the
plane's force is the sum of (113) over a fine lattice of wall particles,
the switch and the plane's rectangle hold, the 3D tank stays at rest on
them with the loads of hydrostatics, and a case without planes refuses
them."""
import json
import math

import h5py
import numpy as np
import pytest

from conftest import run_gsph
from gsph.lennard_jones import plane_forces, wall_forces

R0, A = 0.01, 5.0
FLOOR = (np.zeros((1, 3)), np.array([[0.0, 0.0, 1.0]]),
         np.array([[-1.0, -1.0]]), np.array([[1.0, 1.0]]), np.array([[0, 1]]))


def plane(x, v, G0, switch=True, walls=FLOOR):
    p0, nrm, lo, hi, axes = walls
    return plane_forces(np.atleast_2d(x), np.atleast_2d(v), np.ones(len(np.atleast_2d(x))),
                        p0, nrm, lo, hi, axes, R0, G0, switch)


@pytest.mark.parametrize("z_over_r0", [0.3, 0.5, 0.7])
def test_the_plane_is_the_continuum_of_its_wall_particles(z_over_r0):
    """(113) summed over wall particles at spacing ds on the plane, a
    fluid particle above an arbitrary point of the lattice: the sum tends to
    G0 (u - 1)^2 (u + 2)/3 with G0 = 2 pi A r0/ds^2 (to 2e-3 at ds = r0/50)."""
    ds = R0 / 50.0
    k = np.arange(-60, 61)
    X, Y = np.meshgrid(k * ds, k * ds, indexing="ij")
    xw = np.column_stack([X.ravel(), Y.ravel(), np.zeros(X.size)])
    nw = np.tile([0.0, 0.0, 1.0], (len(xw), 1))
    x = np.array([[0.37 * ds, 0.81 * ds, z_over_r0 * R0]])
    v = np.array([[0.0, 0.0, -1.0]])
    ip = np.array([0, len(xw)], dtype=np.int64)
    ind = np.arange(len(xw), dtype=np.int32)
    F, _, _ = wall_forces(ip, ind, x, v, np.ones(1), xw, nw, np.zeros_like(xw), R0, A,
                          True, 0.0, False)
    G0 = 2.0 * math.pi * A * R0 / ds ** 2
    Fp, contacts, mag = plane(x, v, G0)
    u = 1.0 / z_over_r0
    assert Fp[0, 2] == pytest.approx(G0 * (u - 1) ** 2 * (u + 2) / 3, rel=1e-14)
    assert contacts == 1 and mag[0, 0] == Fp[0, 2]
    assert Fp[0, 2] == pytest.approx(F[0, 2], rel=2e-3)
    assert abs(F[0, 0]) + abs(F[0, 1]) == 0.0 and Fp[0, 0] == Fp[0, 1] == 0.0


def test_the_switch_the_cutoff_and_the_rectangle():
    G0 = 1.0
    x = np.array([[0.0, 0.0, 0.5 * R0],      # approaching: pushed
                  [0.0, 0.0, 0.5 * R0],      # receding: not (112)
                  [0.0, 0.0, 1.01 * R0],     # beyond r0
                  [1.5, 0.0, 0.5 * R0],      # its foot outside the rectangle
                  [0.0, 0.0, -0.5 * R0]])    # behind the plane
    v = np.array([[0, 0, -1.0], [0, 0, 1.0], [0, 0, -1.0], [0, 0, -1.0], [0, 0, -1.0]])
    F, contacts, _ = plane(x, v, G0)
    assert contacts == 1 and F[0, 2] > 0 and not F[1:].any()
    F, contacts, _ = plane(x, v, G0, switch=False)
    assert contacts == 2 and F[1, 2] == F[0, 2]


@pytest.mark.parametrize("model, walls", [("planes", "\nPOLYGONS 5 25\n"),
                                          ("facets", "\nPOLYGONS 10 40\n")])
def test_the_3d_tank_on_its_surfaces_carries_its_weight(tmp_path, model, walls):
    """hydrostatic_3d with -gsph_wall_model planes (the five rectangles) or
    facets (their ten triangles, gsph/wall_facets.py), 10 steps: no wall
    particles in the frames, the walls in walls.vtk, the bottom carrying the
    water's weight within 1 % (as over the wall particles,
    tests/test_wall_loads.py) and the water at rest."""
    out = tmp_path / "o"
    run_gsph("-gsph_case", "hydrostatic_3d", "-gsph_wall_model", model,
             "-gsph_hydrostatic_3d_nz", "6", "-ts_max_steps", "10", "-gsph_png", "0",
             "-gsph_output_dir", out)
    s = json.loads((out / "summary.json").read_text())
    assert s["n_wall"] == 0 and s["wall_model"] == model
    vtk = (out / "walls.vtk").read_text()
    assert walls in vtk and (model != "planes" or vtk.count("\n4 ") == 5)
    with h5py.File(sorted(out.glob("particles_*.h5"))[-1]) as f:
        assert not (f["kind"][()] == 1).any()
        weight = float(f["mass"][()][f["kind"][()] == 0].sum()) * 9.81
    assert s["max_speed"] < 1e-3 * s["sqrt_gH"], s["max_speed"]
    assert -s["wall_forces_final"]["zmin"][2] == pytest.approx(weight, rel=1e-2)


def test_planes_are_refused_where_the_case_has_none(tmp_path):
    p = run_gsph("-gsph_case", "hydrostatic", "-gsph_wall_model", "planes",
                 "-gsph_output_dir", tmp_path / "o", check=False)
    assert p.returncode == 2
    lines = [ln for ln in p.stderr.splitlines() if "error" in ln]
    assert len(lines) == 1 and "-gsph_wall_model planes" in lines[0], p.stderr
    assert "valid: particles" in lines[0]
    assert not (tmp_path / "o").exists()
