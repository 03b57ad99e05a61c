"""Ghost boundary nodes (``-gsph_wall_nodes_layout ghosts``, the default):
the mirror images of the fluid particles near a wall, rebuilt at each
evaluation, so that a wall is a symmetry line of the approximation.

The fixed rows (``rows``) break that symmetry: sliding the fluid along them
changes the forces, and in the still tank the bottom rows' horizontal shear
was a growing mode (eigenvalue +5.9 1/s of the linearised standing-wave
channel at half resolution; the noise that took over the standing wave)."""
from __future__ import annotations

import numpy as np
import pytest

from conftest import make_sim
from gsph import fluid


def _state(sim):
    x, v, rho = (np.array(a) for a in sim.unpack(sim.Y))
    return x, v, rho


def test_ghost_nodes_are_the_mirror_images_of_the_particles():
    """The tank's ghosts: each particle within twice the support of a wall
    reflected across it, and across both walls of a corner; volumes the
    particle's, densities its pressure plus rho0 g.(x_g - x_i), velocity
    parameters reflected (free slip: the normal component reversed)."""
    sim = make_sim("hydrostatic", gsph_resolution="0.5")
    try:
        b, cfg = sim.boundary, sim.cfg
        assert b.follow and b.mode == "freeslip"
        x, v, rho = _state(sim)
        vol = sim.table.mass / rho
        rng = np.random.default_rng(3)
        v = rng.normal(size=v.shape)
        b.update_mirror(sim.evaluator.approx, x, vol, rho, sim.table.rho0_p,
                        sim.table.kappa_p, v)
        reach = 2.0 * cfg.cutoff
        (pl, _, _), (pb, _, _), (pr, _, _) = b.planes     # left, bottom, right
        left, right = x[:, 0] - pl[0] < reach, pr[0] - x[:, 0] < reach
        bottom = x[:, 1] - pb[1] < reach
        # the order of mirror_groups: the planes, then the corners (0, 1), (2, 1)
        groups = ((left, "L"), (bottom, "B"), (right, "R"), (left & bottom, "LB"),
                  (right & bottom, "RB"))

        def reflect(a, about_walls):
            out = []
            for m, walls in groups:
                g = a[m].copy()
                for w in walls:
                    c = 1 if w == "B" else 0
                    at = {"L": pl[0], "R": pr[0], "B": pb[1]}[w] if about_walls else 0.0
                    g[:, c] = 2.0 * at - g[:, c]
                out.append(g)
            return np.concatenate(out)

        want_x = reflect(x, True)
        src = np.concatenate([np.where(m)[0] for m, _ in groups])
        assert b.n == len(want_x) > 0
        np.testing.assert_allclose(b.x, want_x, rtol=0, atol=1e-15)
        np.testing.assert_array_equal(b.v, reflect(v, False))
        np.testing.assert_array_equal(b.vol, vol[src])
        p = fluid.tait_pressure(rho[src], cfg.rho0, cfg.kappa, cfg.gamma)
        pg = fluid.tait_pressure(b.rho, cfg.rho0, cfg.kappa, cfg.gamma)
        np.testing.assert_allclose(pg, p + cfg.rho0 * 9.81 * (x[src, 1] - want_x[:, 1]),
                                   rtol=0, atol=1e-9 * cfg.rho0 * 9.81)
        # the drift's parameters: the same reflections of new ones
        v2 = rng.normal(size=v.shape)
        vn = b.nodal_velocity(v2)
        np.testing.assert_array_equal(vn, np.concatenate([v2, reflect(v2, False)]))
    finally:
        sim.destroy()


def test_no_slip_ghosts_take_the_parameters_reversed():
    sim = make_sim("poiseuille", gsph_poiseuille_ny="10")
    try:
        b = sim.boundary
        assert b.follow and b.mode == "noslip"
        x, v, rho = _state(sim)
        v = np.random.default_rng(4).normal(size=v.shape)
        vn = b.nodal_velocity(v)
        src = np.concatenate([idx for idx, _ in b._groups])
        np.testing.assert_array_equal(vn[len(v):], -v[src])
    finally:
        sim.destroy()


def _accelerations(layout, shift_dx=0.0, bend=None):
    """The standing-wave channel at rest (half resolution, stabilisers
    off): the accelerations with the fluid moved by ``shift_dx`` dx along
    the bottom, or the bottom rows' shear stiffness ``(phi . M da/dx) /
    (phi . M phi)`` for ``bend`` = True."""
    sim = make_sim("standing_wave", gsph_resolution="0.5", gsph_standing_wave_amplitude="1e-9",
                   gsph_wall_nodes_layout=layout, gsph_delta="0", gsph_shift="0")
    try:
        x, v, rho = _state(sim)
        v[:] = 0.0
        dx = sim.case.dx
        if bend:
            phi = np.exp(-(x[:, 1] - x[:, 1].min()) / (1.2 * dx))
            eps = 1e-6 * dx
            a = []
            for s in (eps, -eps):
                xs = x.copy()
                xs[:, 0] += s * phi
                a.append(sim.evaluate(xs, v, rho, 0.0).acceleration[:, 0].copy())
            m = sim.table.mass
            return float((m * phi * (a[0] - a[1]) / (2 * eps)).sum() / (m * phi * phi).sum())
        a0 = sim.evaluate(x, v, rho, 0.0).acceleration.copy()
        xs = x.copy()
        xs[:, 0] += shift_dx * dx
        return float(np.abs(sim.evaluate(xs, v, rho, 0.0).acceleration - a0).max())
    finally:
        sim.destroy()


@pytest.mark.parametrize("layout", ["ghosts", "rows"])
def test_sliding_along_a_free_slip_wall(layout):
    """Moving the whole periodic channel by 0.3 dx along its bottom: with
    ghosts the accelerations are the same to round-off (measured 3.5e-13
    m/s^2); over fixed rows they change by 0.15 m/s^2 (measured)."""
    da = _accelerations(layout, shift_dx=0.3)
    if layout == "ghosts":
        assert da < 1e-10, da
    else:
        assert da > 0.05, da


@pytest.mark.parametrize("layout", ["ghosts", "rows"])
def test_bottom_rows_shear_is_restored(layout):
    """The growing mode of the rows: a horizontal displacement of the
    bottom rows, exp(-z/1.2 dx), pushes them further (stiffness +25.6
    1/s^2 measured over rows, a growth rate of 5 1/s) and is pushed back
    with ghosts (-16.8 1/s^2)."""
    k = _accelerations(layout, bend=True)
    if layout == "ghosts":
        assert k < -5.0, k
    else:
        assert k > 10.0, k


def test_no_slip_ghosts_behind_a_sliding_lid():
    """The cavity's lid slides at U along itself: ghosts behind it take
    2 U - v, behind a side wall -v, and behind the lid's corners v - 2 U
    (across the lid first, so the side walls stay impermeable up to it, as
    the fixed rows' corner nodes have it)."""
    sim = make_sim("cavity", gsph_cavity_nx="16")
    try:
        b = sim.boundary
        assert b.follow and b.mode == "noslip"
        U = np.array([1.0, 0.0])
        assert np.array_equal(b.plane_v[3], U)
        _, v, _ = _state(sim)
        v = np.random.default_rng(5).normal(size=v.shape)
        vn = b.nodal_velocity(v)[len(v):]
        at = 0
        for idx, chain in b._groups:
            want = {(0,): -v[idx], (1,): -v[idx], (2,): -v[idx], (3,): 2 * U - v[idx],
                    (0, 1): v[idx], (2, 1): v[idx], (0, 3): v[idx] - 2 * U,
                    (2, 3): v[idx] - 2 * U}[tuple(chain)]
            np.testing.assert_allclose(vn[at:at + len(idx)], want, rtol=0, atol=1e-15)
            at += len(idx)
        assert at == b.n
    finally:
        sim.destroy()
